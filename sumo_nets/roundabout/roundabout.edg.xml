<?xml version="1.0" encoding="UTF-8"?>
<!-- Arms: <arm>_in (towards the ring) and <arm>_out, 2 lanes, 50 km/h. Ring: counter-clockwise
     (right-hand traffic) r_nw, r_ws, r_se, r_en, 2 lanes, 30 km/h, declared as a roundabout. -->
<edges>
    <edge id="n_in"  from="n0" to="rn" numLanes="2" speed="13.89" priority="5"/>
    <edge id="n_out" from="rn" to="n0" numLanes="2" speed="13.89" priority="5"/>
    <edge id="w_in"  from="w0" to="rw" numLanes="2" speed="13.89" priority="5"/>
    <edge id="w_out" from="rw" to="w0" numLanes="2" speed="13.89" priority="5"/>
    <edge id="s_in"  from="s0" to="rs" numLanes="2" speed="13.89" priority="5"/>
    <edge id="s_out" from="rs" to="s0" numLanes="2" speed="13.89" priority="5"/>
    <edge id="e_in"  from="e0" to="re" numLanes="2" speed="13.89" priority="5"/>
    <edge id="e_out" from="re" to="e0" numLanes="2" speed="13.89" priority="5"/>
    <edge id="r_nw" from="rn" to="rw" numLanes="2" speed="8.33" priority="10" shape="0.00,25.00 -4.34,24.62 -8.55,23.49 -12.50,21.65 -16.07,19.15 -19.15,16.07 -21.65,12.50 -23.49,8.55 -24.62,4.34 -25.00,0.00"/>
    <edge id="r_ws" from="rw" to="rs" numLanes="2" speed="8.33" priority="10" shape="-25.00,0.00 -24.62,-4.34 -23.49,-8.55 -21.65,-12.50 -19.15,-16.07 -16.07,-19.15 -12.50,-21.65 -8.55,-23.49 -4.34,-24.62 -0.00,-25.00"/>
    <edge id="r_se" from="rs" to="re" numLanes="2" speed="8.33" priority="10" shape="-0.00,-25.00 4.34,-24.62 8.55,-23.49 12.50,-21.65 16.07,-19.15 19.15,-16.07 21.65,-12.50 23.49,-8.55 24.62,-4.34 25.00,-0.00"/>
    <edge id="r_en" from="re" to="rn" numLanes="2" speed="8.33" priority="10" shape="25.00,0.00 24.62,4.34 23.49,8.55 21.65,12.50 19.15,16.07 16.07,19.15 12.50,21.65 8.55,23.49 4.34,24.62 0.00,25.00"/>
    <roundabout nodes="rn rw rs re" edges="r_nw r_ws r_se r_en"/>
</edges>
