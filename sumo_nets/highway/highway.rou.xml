<?xml version="1.0" encoding="UTF-8"?>
<!-- Highway demand: mainline cars and trucks (trucks limited to 90 km/h), on-ramp traffic merging via the
     acceleration lane, traffic leaving at the off-ramp. -->
<routes>
    <vType id="car" vClass="passenger" length="4.5" minGap="2.5" accel="2.6" decel="4.5" sigma="0.5" speedDev="0.1" maxSpeed="44.0"/>
    <vType id="truck" vClass="truck" length="16.5" minGap="3.0" accel="1.1" decel="4.0" sigma="0.5" maxSpeed="25.0" speedDev="0.05"/>

    <flow id="main_through" type="car"   begin="0" end="3600" vehsPerHour="2400" from="hw_in" to="hw_out" departLane="best" departSpeed="desired"/>
    <flow id="main_exit"    type="car"   begin="0" end="3600" vehsPerHour="360"  from="hw_in" to="off_ramp" departLane="best" departSpeed="desired"/>
    <flow id="main_truck"   type="truck" begin="0" end="3600" vehsPerHour="300"  from="hw_in" to="hw_out" departLane="best" departSpeed="desired"/>
    <flow id="main_truck_exit" type="truck" begin="0" end="3600" vehsPerHour="40" from="hw_in" to="off_ramp" departLane="best" departSpeed="desired"/>
    <flow id="ramp_through" type="car"   begin="0" end="3600" vehsPerHour="450"  from="on_ramp" to="hw_out" departLane="best" departSpeed="desired"/>
    <flow id="ramp_exit"    type="car"   begin="0" end="3600" vehsPerHour="50"   from="on_ramp" to="off_ramp" departLane="best" departSpeed="desired"/>
    <flow id="ramp_truck"   type="truck" begin="0" end="3600" vehsPerHour="40"   from="on_ramp" to="hw_out" departLane="best" departSpeed="desired"/>
</routes>
