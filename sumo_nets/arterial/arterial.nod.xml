<?xml version="1.0" encoding="UTF-8"?>
<!-- Arterial corridor west (w0) to east (e0), 1450 m, signalised junctions j1, j2, j3 with side streets
     to the north (jKn) and south (jKs), 200 m each. -->
<nodes>
    <node id="w0" x="0.0" y="0.0" type="dead_end"/>
    <node id="j1" x="300.0" y="0.0" type="traffic_light" tlType="static"/>
    <node id="j2" x="700.0" y="0.0" type="traffic_light" tlType="static"/>
    <node id="j3" x="1100.0" y="0.0" type="traffic_light" tlType="static"/>
    <node id="e0" x="1450.0" y="0.0" type="dead_end"/>
    <node id="j1n" x="300.0" y="200.0" type="dead_end"/>
    <node id="j1s" x="300.0" y="-200.0" type="dead_end"/>
    <node id="j2n" x="700.0" y="200.0" type="dead_end"/>
    <node id="j2s" x="700.0" y="-200.0" type="dead_end"/>
    <node id="j3n" x="1100.0" y="200.0" type="dead_end"/>
    <node id="j3s" x="1100.0" y="-200.0" type="dead_end"/>
</nodes>
