<?xml version="1.0" encoding="UTF-8"?>
<!-- whsumo edge types for netconvert. An aisle is one one-way lane of a two-way street; the lane
     sits to the right of the junction-to-junction line (spreadType right), so the two opposite
     aisles of a street lie side by side exactly on their two rows (or columns) of cells. Width and
     speed are set per edge from cell_m and the robot's maximum speed. -->
<types>
    <type id="aisle" numLanes="1" priority="1" speed="1.0" width="1.0" spreadType="right"/>
</types>
