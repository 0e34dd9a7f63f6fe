<?xml version="1.0" encoding="UTF-8"?>
<!-- Corridor: 2 lanes per direction, edge <from>_<to>. Speed zones (both directions):
     w0-j1 50 km/h, j1-j2 30 km/h (school zone), j2-j3 70 km/h, j3-e0 50 km/h.
     Side streets: 1 lane per direction, 50 km/h. -->
<edges>
    <!-- 50 km/h -->
    <edge id="w0_j1" from="w0" to="j1" numLanes="2" speed="13.89" priority="3"/>
    <edge id="j1_w0" from="j1" to="w0" numLanes="2" speed="13.89" priority="3"/>
    <!-- 30 km/h school zone -->
    <edge id="j1_j2" from="j1" to="j2" numLanes="2" speed="8.33" priority="3"/>
    <edge id="j2_j1" from="j2" to="j1" numLanes="2" speed="8.33" priority="3"/>
    <!-- 70 km/h -->
    <edge id="j2_j3" from="j2" to="j3" numLanes="2" speed="19.44" priority="3"/>
    <edge id="j3_j2" from="j3" to="j2" numLanes="2" speed="19.44" priority="3"/>
    <!-- 50 km/h -->
    <edge id="j3_e0" from="j3" to="e0" numLanes="2" speed="13.89" priority="3"/>
    <edge id="e0_j3" from="e0" to="j3" numLanes="2" speed="13.89" priority="3"/>
    <!-- side streets -->
    <edge id="j1n_j1" from="j1n" to="j1" numLanes="1" speed="13.89" priority="1"/>
    <edge id="j1_j1n" from="j1" to="j1n" numLanes="1" speed="13.89" priority="1"/>
    <edge id="j1s_j1" from="j1s" to="j1" numLanes="1" speed="13.89" priority="1"/>
    <edge id="j1_j1s" from="j1" to="j1s" numLanes="1" speed="13.89" priority="1"/>
    <edge id="j2n_j2" from="j2n" to="j2" numLanes="1" speed="13.89" priority="1"/>
    <edge id="j2_j2n" from="j2" to="j2n" numLanes="1" speed="13.89" priority="1"/>
    <edge id="j2s_j2" from="j2s" to="j2" numLanes="1" speed="13.89" priority="1"/>
    <edge id="j2_j2s" from="j2" to="j2s" numLanes="1" speed="13.89" priority="1"/>
    <edge id="j3n_j3" from="j3n" to="j3" numLanes="1" speed="13.89" priority="1"/>
    <edge id="j3_j3n" from="j3" to="j3n" numLanes="1" speed="13.89" priority="1"/>
    <edge id="j3s_j3" from="j3s" to="j3" numLanes="1" speed="13.89" priority="1"/>
    <edge id="j3_j3s" from="j3" to="j3s" numLanes="1" speed="13.89" priority="1"/>
</edges>
