<?xml version="1.0" encoding="UTF-8"?>
<!-- Bus stops of line 100 on the rightmost corridor lane, two per direction. -->
<additional>
    <busStop id="bs_eb_school" lane="j1_j2_0" startPos="200.0" endPos="220.0" lines="100" friendlyPos="true"/>
    <busStop id="bs_eb_centre" lane="j3_e0_0" startPos="150.0" endPos="170.0" lines="100" friendlyPos="true"/>
    <busStop id="bs_wb_centre" lane="e0_j3_0" startPos="150.0" endPos="170.0" lines="100" friendlyPos="true"/>
    <busStop id="bs_wb_school" lane="j2_j1_0" startPos="150.0" endPos="170.0" lines="100" friendlyPos="true"/>
</additional>
