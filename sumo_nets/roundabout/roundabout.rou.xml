<?xml version="1.0" encoding="UTF-8"?>
<!-- Roundabout demand: from each arm to the 1st (right), 2nd (straight) and 3rd (left) exit, plus trucks. -->
<routes>
    <vType id="car" vClass="passenger" length="4.5" minGap="2.5" accel="2.6" decel="4.5" sigma="0.5" speedDev="0.1"/>
    <vType id="truck" vClass="truck" length="10.0" minGap="3.0" accel="1.3" decel="4.0" sigma="0.5" maxSpeed="25.0" speedDev="0.05"/>

    <flow id="n_exit1" type="car" begin="0" end="3600" vehsPerHour="150" from="n_in" to="w_out" departLane="best" departSpeed="max"/>
    <flow id="n_exit2" type="car" begin="0" end="3600" vehsPerHour="270" from="n_in" to="s_out" departLane="best" departSpeed="max"/>
    <flow id="n_exit3" type="car" begin="0" end="3600" vehsPerHour="140" from="n_in" to="e_out" departLane="best" departSpeed="max"/>
    <flow id="n_truck" type="truck" begin="0" end="3600" vehsPerHour="20" from="n_in" to="s_out" departLane="best" departSpeed="max"/>
    <flow id="w_exit1" type="car" begin="0" end="3600" vehsPerHour="110" from="w_in" to="s_out" departLane="best" departSpeed="max"/>
    <flow id="w_exit2" type="car" begin="0" end="3600" vehsPerHour="200" from="w_in" to="e_out" departLane="best" departSpeed="max"/>
    <flow id="w_exit3" type="car" begin="0" end="3600" vehsPerHour="100" from="w_in" to="n_out" departLane="best" departSpeed="max"/>
    <flow id="w_truck" type="truck" begin="0" end="3600" vehsPerHour="20" from="w_in" to="e_out" departLane="best" departSpeed="max"/>
    <flow id="s_exit1" type="car" begin="0" end="3600" vehsPerHour="150" from="s_in" to="e_out" departLane="best" departSpeed="max"/>
    <flow id="s_exit2" type="car" begin="0" end="3600" vehsPerHour="270" from="s_in" to="n_out" departLane="best" departSpeed="max"/>
    <flow id="s_exit3" type="car" begin="0" end="3600" vehsPerHour="140" from="s_in" to="w_out" departLane="best" departSpeed="max"/>
    <flow id="s_truck" type="truck" begin="0" end="3600" vehsPerHour="20" from="s_in" to="n_out" departLane="best" departSpeed="max"/>
    <flow id="e_exit1" type="car" begin="0" end="3600" vehsPerHour="110" from="e_in" to="n_out" departLane="best" departSpeed="max"/>
    <flow id="e_exit2" type="car" begin="0" end="3600" vehsPerHour="200" from="e_in" to="w_out" departLane="best" departSpeed="max"/>
    <flow id="e_exit3" type="car" begin="0" end="3600" vehsPerHour="100" from="e_in" to="s_out" departLane="best" departSpeed="max"/>
    <flow id="e_truck" type="truck" begin="0" end="3600" vehsPerHour="20" from="e_in" to="w_out" departLane="best" departSpeed="max"/>
</routes>
