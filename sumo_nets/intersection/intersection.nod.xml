<?xml version="1.0" encoding="UTF-8"?>
<!-- Signalised 4-way intersection. C is the signalised junction; n1/e1/s1/w1 mark where the
     left-turn pocket begins (100 m before the stop line); n0/e0/s0/w0 are the network ends. -->
<nodes>
    <node id="C"  x="0.0"    y="0.0"    type="traffic_light" tlType="static" tlLayout="opposites"/>
    <node id="n1" x="0.0"    y="100.0"  type="priority"/>
    <node id="n0" x="0.0"    y="400.0"  type="dead_end"/>
    <node id="e1" x="100.0"  y="0.0"    type="priority"/>
    <node id="e0" x="400.0"  y="0.0"    type="dead_end"/>
    <node id="s1" x="0.0"    y="-100.0" type="priority"/>
    <node id="s0" x="0.0"    y="-400.0" type="dead_end"/>
    <node id="w1" x="-100.0" y="0.0"    type="priority"/>
    <node id="w0" x="-400.0" y="0.0"    type="dead_end"/>
</nodes>
