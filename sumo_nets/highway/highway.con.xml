<?xml version="1.0" encoding="UTF-8"?>
<!-- Lane-exact connections: the acceleration lane (hw_merge_0) has no successor, so merging vehicles must
     change lanes before m2; the deceleration lane (hw_diverge_0) is fed from the right lane and only leads
     to the off-ramp. -->
<connections>
    <connection from="hw_in" to="hw_merge" fromLane="0" toLane="1"/>
    <connection from="hw_in" to="hw_merge" fromLane="1" toLane="2"/>
    <connection from="hw_in" to="hw_merge" fromLane="2" toLane="3"/>
    <connection from="on_ramp" to="hw_merge" fromLane="0" toLane="0"/>

    <connection from="hw_merge" to="hw_mid" fromLane="1" toLane="0"/>
    <connection from="hw_merge" to="hw_mid" fromLane="2" toLane="1"/>
    <connection from="hw_merge" to="hw_mid" fromLane="3" toLane="2"/>

    <connection from="hw_mid" to="hw_diverge" fromLane="0" toLane="0"/>
    <connection from="hw_mid" to="hw_diverge" fromLane="0" toLane="1"/>
    <connection from="hw_mid" to="hw_diverge" fromLane="1" toLane="2"/>
    <connection from="hw_mid" to="hw_diverge" fromLane="2" toLane="3"/>

    <connection from="hw_diverge" to="off_ramp" fromLane="0" toLane="0"/>
    <connection from="hw_diverge" to="hw_out" fromLane="1" toLane="0"/>
    <connection from="hw_diverge" to="hw_out" fromLane="2" toLane="1"/>
    <connection from="hw_diverge" to="hw_out" fromLane="3" toLane="2"/>
</connections>
