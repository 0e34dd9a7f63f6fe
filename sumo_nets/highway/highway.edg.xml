<?xml version="1.0" encoding="UTF-8"?>
<!-- Mainline 120 km/h (33.33 m/s), 3 lanes; hw_merge and hw_diverge have a 4th lane (index 0, rightmost):
     the acceleration lane from the on-ramp and the deceleration lane to the off-ramp. Ramps 80 km/h, 1 lane. -->
<edges>
    <edge id="hw_in"      from="hw0" to="m1"   numLanes="3" speed="33.33" priority="10"/>
    <edge id="hw_merge"   from="m1"  to="m2"   numLanes="4" speed="33.33" priority="10"/>
    <edge id="hw_mid"     from="m2"  to="d1"   numLanes="3" speed="33.33" priority="10"/>
    <edge id="hw_diverge" from="d1"  to="d2"   numLanes="4" speed="33.33" priority="10"/>
    <edge id="hw_out"     from="d2"  to="hw1"  numLanes="3" speed="33.33" priority="10"/>
    <edge id="on_ramp"    from="r0"  to="m1"   numLanes="1" speed="22.22" priority="5" shape="350.0,-160.0 600.0,-40.0 800.0,-9.6"/>
    <edge id="off_ramp"   from="d2"  to="off0" numLanes="1" speed="22.22" priority="5" shape="1700.0,-9.6 1900.0,-40.0 2100.0,-160.0"/>
</edges>
