<?xml version="1.0" encoding="UTF-8"?>
<!-- whsumo sumo-gui settings template. `whsumo export` fills in the viewport (centred on the
     floor, zoomed to fit it) and may add a <snapshot>. Stations are off-road parkingAreas drawn
     as one box per bay beside their lane (red while a robot is parked); their "P" signs are
     drawn small (add_exaggeration) so they do not hide 1 m lanes; sectors are blue outline
     polygons below the roads. -->
<viewsettings>
    <scheme name="whsumo">
        <background backgroundColor="white" showGrid="0"/>
        <additionals addMode="0" add_exaggeration="0.25"/>
    </scheme>
    <delay value="50"/>
    <viewport zoom="100" x="0" y="0"/>
</viewsettings>
