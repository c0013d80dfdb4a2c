<?xml version="1.0" encoding="UTF-8"?>
<!-- whsumo sumo-gui settings template. `whsumo export` fills in the viewport (centred on the
     floor, zoomed to fit it) and may add a <snapshot>.
     - Roads light grey, junctions a shade darker, on white; no right-of-way bars at lane ends
       (sumo-gui's grey boxes for "right before left" would look like obstacles).
     - The uniform road colour needs a named entry, the junction one an unnamed one.
     - Robots at their real size (exaggeration 1, never a minimum size), drawn as boxes, i.e.
       their true footprint; blinkers off: sumo-gui draws a blinker as a yellow hexagon of
       fixed 0.5 m radius, which on the lab's 0.18 m robots looked like two unexplained yellow
       hexagons whenever robots left or entered a bay.
     - Stations are off-road parkingAreas; their "P" signs and lot outlines are hidden by a
       tiny add_exaggeration (sumo-gui draws them only when scale x exaggeration >= 1, i.e.
       beyond 1000 pixels per metre here). The bay colours come from the station polys of the
       additional file (blue robot, amber task, green working stations), sectors are blue
       outline polys above the roads. -->
<viewsettings>
    <scheme name="whsumo">
        <background backgroundColor="white" showGrid="0"/>
        <edges laneEdgeMode="0" showLinkRules="0" showLinkDecals="0" showRails="0" hideConnectors="1"
               widthExaggeration="1" minSize="0">
            <colorScheme name="uniform">
                <entry color="205,205,205" name="road"/>
            </colorScheme>
        </edges>
        <vehicles vehicleMode="0" vehicleQuality="1" showBlinker="0" vehicle_minSize="0"
                  vehicle_exaggeration="1" vehicle_constantSize="0"/>
        <junctions junctionMode="0" drawShape="1">
            <colorScheme name="uniform">
                <entry color="175,175,175"/>
            </colorScheme>
        </junctions>
        <additionals addMode="0" add_exaggeration="0.001"/>
        <polys polyMode="0" poly_exaggeration="1"/>
    </scheme>
    <delay value="50"/>
    <viewport zoom="100" x="0" y="0"/>
</viewsettings>
