<?xml version="1.0" encoding="UTF-8"?>
<!-- Every road has a 2 m sidewalk (lane 0, added by sidewalkWidth on top of numLanes), so car lanes are
     1..numLanes counted from the right. Approach: <arm>_approach (300 m, 2 car lanes) then <arm>_in
     (100 m, 3 car lanes: 1 right+straight, 2 straight, 3 dedicated left). Departure: <arm>_out (100 m)
     then <arm>_exit (300 m), 2 car lanes. 50 km/h everywhere. -->
<edges>
    <edge id="n_approach" from="n0" to="n1" numLanes="2" speed="13.89" priority="3" sidewalkWidth="2.0"/>
    <edge id="n_in"       from="n1" to="C"  numLanes="3" speed="13.89" priority="3" sidewalkWidth="2.0"/>
    <edge id="n_out"      from="C"  to="n1" numLanes="2" speed="13.89" priority="3" sidewalkWidth="2.0"/>
    <edge id="n_exit"     from="n1" to="n0" numLanes="2" speed="13.89" priority="3" sidewalkWidth="2.0"/>

    <edge id="e_approach" from="e0" to="e1" numLanes="2" speed="13.89" priority="3" sidewalkWidth="2.0"/>
    <edge id="e_in"       from="e1" to="C"  numLanes="3" speed="13.89" priority="3" sidewalkWidth="2.0"/>
    <edge id="e_out"      from="C"  to="e1" numLanes="2" speed="13.89" priority="3" sidewalkWidth="2.0"/>
    <edge id="e_exit"     from="e1" to="e0" numLanes="2" speed="13.89" priority="3" sidewalkWidth="2.0"/>

    <edge id="s_approach" from="s0" to="s1" numLanes="2" speed="13.89" priority="3" sidewalkWidth="2.0"/>
    <edge id="s_in"       from="s1" to="C"  numLanes="3" speed="13.89" priority="3" sidewalkWidth="2.0"/>
    <edge id="s_out"      from="C"  to="s1" numLanes="2" speed="13.89" priority="3" sidewalkWidth="2.0"/>
    <edge id="s_exit"     from="s1" to="s0" numLanes="2" speed="13.89" priority="3" sidewalkWidth="2.0"/>

    <edge id="w_approach" from="w0" to="w1" numLanes="2" speed="13.89" priority="3" sidewalkWidth="2.0"/>
    <edge id="w_in"       from="w1" to="C"  numLanes="3" speed="13.89" priority="3" sidewalkWidth="2.0"/>
    <edge id="w_out"      from="C"  to="w1" numLanes="2" speed="13.89" priority="3" sidewalkWidth="2.0"/>
    <edge id="w_exit"     from="w1" to="w0" numLanes="2" speed="13.89" priority="3" sidewalkWidth="2.0"/>
</edges>
