<?xml version="1.0" encoding="UTF-8"?>
<!-- Arterial demand: corridor through traffic both ways, turning traffic to/from the side streets,
     trucks, and bus line 100 (every 5 min per direction) stopping at two bus stops. -->
<routes>
    <vType id="car" vClass="passenger" length="4.5" minGap="2.5" accel="2.6" decel="4.5" sigma="0.5" speedDev="0.1"/>
    <vType id="truck" vClass="truck" length="10.0" minGap="3.0" accel="1.3" decel="4.0" sigma="0.5" maxSpeed="25.0" speedDev="0.05"/>
    <vType id="bus" vClass="bus" length="12.0" minGap="3.0" accel="1.2" decel="4.0" sigma="0.5" maxSpeed="22.0" speedDev="0.05"/>

    <!-- corridor -->
    <flow id="eb_through" type="car" begin="0" end="3600" vehsPerHour="480" from="w0_j1" to="j3_e0" departLane="best" departSpeed="max"/>
    <flow id="wb_through" type="car" begin="0" end="3600" vehsPerHour="480" from="e0_j3" to="j1_w0" departLane="best" departSpeed="max"/>
    <flow id="eb_truck" type="truck" begin="0" end="3600" vehsPerHour="30" from="w0_j1" to="j3_e0" departLane="best" departSpeed="max"/>
    <flow id="wb_truck" type="truck" begin="0" end="3600" vehsPerHour="30" from="e0_j3" to="j1_w0" departLane="best" departSpeed="max"/>
    <flow id="bus_eb" type="bus" line="100" begin="10" end="3600" period="300" from="w0_j1" to="j3_e0" departLane="best" departSpeed="max">
        <stop busStop="bs_eb_school" duration="20"/>
        <stop busStop="bs_eb_centre" duration="20"/>
    </flow>
    <flow id="bus_wb" type="bus" line="100" begin="160" end="3600" period="300" from="e0_j3" to="j1_w0" departLane="best" departSpeed="max">
        <stop busStop="bs_wb_centre" duration="20"/>
        <stop busStop="bs_wb_school" duration="20"/>
    </flow>
    <!-- corridor traffic turning off into side streets -->
    <flow id="eb_to_j1n" type="car" begin="0" end="3600" vehsPerHour="30" from="w0_j1" to="j1_j1n" departLane="best" departSpeed="max"/>
    <flow id="wb_to_j1n" type="car" begin="0" end="3600" vehsPerHour="30" from="e0_j3" to="j1_j1n" departLane="best" departSpeed="max"/>
    <flow id="eb_to_j1s" type="car" begin="0" end="3600" vehsPerHour="30" from="w0_j1" to="j1_j1s" departLane="best" departSpeed="max"/>
    <flow id="wb_to_j1s" type="car" begin="0" end="3600" vehsPerHour="30" from="e0_j3" to="j1_j1s" departLane="best" departSpeed="max"/>
    <flow id="eb_to_j2n" type="car" begin="0" end="3600" vehsPerHour="30" from="w0_j1" to="j2_j2n" departLane="best" departSpeed="max"/>
    <flow id="wb_to_j2n" type="car" begin="0" end="3600" vehsPerHour="30" from="e0_j3" to="j2_j2n" departLane="best" departSpeed="max"/>
    <flow id="eb_to_j2s" type="car" begin="0" end="3600" vehsPerHour="30" from="w0_j1" to="j2_j2s" departLane="best" departSpeed="max"/>
    <flow id="wb_to_j2s" type="car" begin="0" end="3600" vehsPerHour="30" from="e0_j3" to="j2_j2s" departLane="best" departSpeed="max"/>
    <flow id="eb_to_j3n" type="car" begin="0" end="3600" vehsPerHour="30" from="w0_j1" to="j3_j3n" departLane="best" departSpeed="max"/>
    <flow id="wb_to_j3n" type="car" begin="0" end="3600" vehsPerHour="30" from="e0_j3" to="j3_j3n" departLane="best" departSpeed="max"/>
    <flow id="eb_to_j3s" type="car" begin="0" end="3600" vehsPerHour="30" from="w0_j1" to="j3_j3s" departLane="best" departSpeed="max"/>
    <flow id="wb_to_j3s" type="car" begin="0" end="3600" vehsPerHour="30" from="e0_j3" to="j3_j3s" departLane="best" departSpeed="max"/>
    <!-- side-street traffic: across the corridor and turning onto it -->
    <flow id="j1n_across" type="car" begin="0" end="3600" vehsPerHour="50" from="j1n_j1" to="j1_j1s" departLane="best" departSpeed="max"/>
    <flow id="j1n_to_e" type="car" begin="0" end="3600" vehsPerHour="50" from="j1n_j1" to="j3_e0" departLane="best" departSpeed="max"/>
    <flow id="j1n_to_w" type="car" begin="0" end="3600" vehsPerHour="50" from="j1n_j1" to="j1_w0" departLane="best" departSpeed="max"/>
    <flow id="j1s_across" type="car" begin="0" end="3600" vehsPerHour="50" from="j1s_j1" to="j1_j1n" departLane="best" departSpeed="max"/>
    <flow id="j1s_to_e" type="car" begin="0" end="3600" vehsPerHour="50" from="j1s_j1" to="j3_e0" departLane="best" departSpeed="max"/>
    <flow id="j1s_to_w" type="car" begin="0" end="3600" vehsPerHour="50" from="j1s_j1" to="j1_w0" departLane="best" departSpeed="max"/>
    <flow id="j2n_across" type="car" begin="0" end="3600" vehsPerHour="50" from="j2n_j2" to="j2_j2s" departLane="best" departSpeed="max"/>
    <flow id="j2n_to_e" type="car" begin="0" end="3600" vehsPerHour="50" from="j2n_j2" to="j3_e0" departLane="best" departSpeed="max"/>
    <flow id="j2n_to_w" type="car" begin="0" end="3600" vehsPerHour="50" from="j2n_j2" to="j1_w0" departLane="best" departSpeed="max"/>
    <flow id="j2s_across" type="car" begin="0" end="3600" vehsPerHour="50" from="j2s_j2" to="j2_j2n" departLane="best" departSpeed="max"/>
    <flow id="j2s_to_e" type="car" begin="0" end="3600" vehsPerHour="50" from="j2s_j2" to="j3_e0" departLane="best" departSpeed="max"/>
    <flow id="j2s_to_w" type="car" begin="0" end="3600" vehsPerHour="50" from="j2s_j2" to="j1_w0" departLane="best" departSpeed="max"/>
    <flow id="j3n_across" type="car" begin="0" end="3600" vehsPerHour="50" from="j3n_j3" to="j3_j3s" departLane="best" departSpeed="max"/>
    <flow id="j3n_to_e" type="car" begin="0" end="3600" vehsPerHour="50" from="j3n_j3" to="j3_e0" departLane="best" departSpeed="max"/>
    <flow id="j3n_to_w" type="car" begin="0" end="3600" vehsPerHour="50" from="j3n_j3" to="j1_w0" departLane="best" departSpeed="max"/>
    <flow id="j3s_across" type="car" begin="0" end="3600" vehsPerHour="50" from="j3s_j3" to="j3_j3n" departLane="best" departSpeed="max"/>
    <flow id="j3s_to_e" type="car" begin="0" end="3600" vehsPerHour="50" from="j3s_j3" to="j3_e0" departLane="best" departSpeed="max"/>
    <flow id="j3s_to_w" type="car" begin="0" end="3600" vehsPerHour="50" from="j3s_j3" to="j1_w0" departLane="best" departSpeed="max"/>
</routes>
