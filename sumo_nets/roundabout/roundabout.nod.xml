<?xml version="1.0" encoding="UTF-8"?>
<!-- 4-arm roundabout, ring radius 25 m (node line; the 2 ring lanes lie just outside it), arms 400 m.
     rn/rw/rs/re are the ring junctions, n0/w0/s0/e0 the arm ends. Priority (yield at entry). -->
<nodes>
    <node id="rn" x="0.00" y="25.00" type="priority"/>
    <node id="rw" x="-25.00" y="0.00" type="priority"/>
    <node id="rs" x="-0.00" y="-25.00" type="priority"/>
    <node id="re" x="25.00" y="0.00" type="priority"/>
    <node id="n0" x="0.00" y="425.00" type="dead_end"/>
    <node id="w0" x="-425.00" y="0.00" type="dead_end"/>
    <node id="s0" x="-0.00" y="-425.00" type="dead_end"/>
    <node id="e0" x="425.00" y="0.00" type="dead_end"/>
</nodes>
