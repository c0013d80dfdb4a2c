<?xml version="1.0" encoding="UTF-8"?>
<!-- whsumo robot vType template. `whsumo export` copies it and fills in what depends on the
     scenario: length, width, maxSpeed, accel, decel (scenario.robot), emergencyDecel (2 x decel),
     tau (= the SUMO step length, the smallest headway SUMO accepts without a collision warning)
     and minGap (a small fraction of a cell, so robots one cell apart can follow each other).
     Everything else here is a fixed choice: a deterministic driver (sigma 0, speedDev 0) that
     never pushes into a gap impatiently. -->
<additional>
    <vType id="robot" vClass="custom1" carFollowModel="Krauss" sigma="0" speedDev="0"
           speedFactor="1" impatience="0" guiShape="passenger" color="200,30,120"
           length="0.8" width="0.6" maxSpeed="1.0" accel="1.0" decel="1.5"
           emergencyDecel="3.0" apparentDecel="1.5" tau="0.25" minGap="0.05"/>
</additional>
