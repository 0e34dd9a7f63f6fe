<?xml version="1.0" encoding="UTF-8"?>
<!-- Eastbound motorway carriageway hw0 -> hw1 (2300 m). On-ramp r0 -> m1 merges into a 250 m acceleration
     lane (m1 -> m2); a 150 m deceleration lane (d1 -> d2) leads to the off-ramp d2 -> off0. -->
<nodes>
    <node id="hw0"  x="0.0"    y="0.0"    type="dead_end"/>
    <node id="m1"   x="800.0"  y="0.0"    type="priority"/>
    <node id="m2"   x="1050.0" y="0.0"    type="priority"/>
    <node id="d1"   x="1550.0" y="0.0"    type="priority"/>
    <node id="d2"   x="1700.0" y="0.0"    type="priority"/>
    <node id="hw1"  x="2300.0" y="0.0"    type="dead_end"/>
    <node id="r0"   x="350.0"  y="-160.0" type="dead_end"/>
    <node id="off0" x="2100.0" y="-160.0" type="dead_end"/>
</nodes>
