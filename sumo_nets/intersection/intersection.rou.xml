<?xml version="1.0" encoding="UTF-8"?>
<!-- Intersection demand: cars + trucks per approach (straight/left/right), bicycles in the rightmost
     car lane, pedestrians walking over the four signalised crossings. -->
<routes>
    <vType id="car" vClass="passenger" length="4.5" minGap="2.5" accel="2.6" decel="4.5" sigma="0.5" speedDev="0.1"/>
    <vType id="truck" vClass="truck" length="10.0" minGap="3.0" accel="1.3" decel="4.0" sigma="0.5" maxSpeed="25.0" speedDev="0.05"/>
    <vType id="bike" vClass="bicycle" length="1.8" minGap="1.0" accel="1.2" decel="3.0" sigma="0.5" maxSpeed="6.0" speedDev="0.15"/>
    <vType id="ped" vClass="pedestrian" speed="1.3" sigma="0.5"/>

    <!-- from north: 510 cars/h + 20 trucks/h + 40 bikes/h -->
    <flow id="n_straight" type="car" begin="0" end="3600" vehsPerHour="320" from="n_approach" to="s_exit" departLane="best" departSpeed="max"/>
    <flow id="n_left" type="car" begin="0" end="3600" vehsPerHour="100" from="n_approach" to="e_exit" departLane="best" departSpeed="max"/>
    <flow id="n_right" type="car" begin="0" end="3600" vehsPerHour="90" from="n_approach" to="w_exit" departLane="best" departSpeed="max"/>
    <flow id="n_truck" type="truck" begin="0" end="3600" vehsPerHour="20" from="n_approach" to="s_exit" departLane="best" departSpeed="max"/>
    <flow id="n_bike" type="bike" begin="0" end="3600" vehsPerHour="40" from="n_approach" to="s_exit" departLane="best" departSpeed="desired"/>

    <!-- from east: 390 cars/h + 20 trucks/h + 40 bikes/h -->
    <flow id="e_straight" type="car" begin="0" end="3600" vehsPerHour="240" from="e_approach" to="w_exit" departLane="best" departSpeed="max"/>
    <flow id="e_left" type="car" begin="0" end="3600" vehsPerHour="80" from="e_approach" to="s_exit" departLane="best" departSpeed="max"/>
    <flow id="e_right" type="car" begin="0" end="3600" vehsPerHour="70" from="e_approach" to="n_exit" departLane="best" departSpeed="max"/>
    <flow id="e_truck" type="truck" begin="0" end="3600" vehsPerHour="20" from="e_approach" to="w_exit" departLane="best" departSpeed="max"/>
    <flow id="e_bike" type="bike" begin="0" end="3600" vehsPerHour="40" from="e_approach" to="w_exit" departLane="best" departSpeed="desired"/>

    <!-- from south: 510 cars/h + 20 trucks/h + 40 bikes/h -->
    <flow id="s_straight" type="car" begin="0" end="3600" vehsPerHour="320" from="s_approach" to="n_exit" departLane="best" departSpeed="max"/>
    <flow id="s_left" type="car" begin="0" end="3600" vehsPerHour="100" from="s_approach" to="w_exit" departLane="best" departSpeed="max"/>
    <flow id="s_right" type="car" begin="0" end="3600" vehsPerHour="90" from="s_approach" to="e_exit" departLane="best" departSpeed="max"/>
    <flow id="s_truck" type="truck" begin="0" end="3600" vehsPerHour="20" from="s_approach" to="n_exit" departLane="best" departSpeed="max"/>
    <flow id="s_bike" type="bike" begin="0" end="3600" vehsPerHour="40" from="s_approach" to="n_exit" departLane="best" departSpeed="desired"/>

    <!-- from west: 390 cars/h + 20 trucks/h + 40 bikes/h -->
    <flow id="w_straight" type="car" begin="0" end="3600" vehsPerHour="240" from="w_approach" to="e_exit" departLane="best" departSpeed="max"/>
    <flow id="w_left" type="car" begin="0" end="3600" vehsPerHour="80" from="w_approach" to="n_exit" departLane="best" departSpeed="max"/>
    <flow id="w_right" type="car" begin="0" end="3600" vehsPerHour="70" from="w_approach" to="s_exit" departLane="best" departSpeed="max"/>
    <flow id="w_truck" type="truck" begin="0" end="3600" vehsPerHour="20" from="w_approach" to="e_exit" departLane="best" departSpeed="max"/>
    <flow id="w_bike" type="bike" begin="0" end="3600" vehsPerHour="40" from="w_approach" to="e_exit" departLane="best" departSpeed="desired"/>

    <!-- pedestrians: along each arm across the junction (crosses one arm), and diagonally (crosses two) -->
    <personFlow id="p_n_s" type="ped" begin="0" end="3600" personsPerHour="90" departPos="random"><walk from="n_in" to="s_out" arrivalPos="random"/></personFlow>
    <personFlow id="p_n_e" type="ped" begin="0" end="3600" personsPerHour="60" departPos="random"><walk from="n_in" to="e_out" arrivalPos="random"/></personFlow>
    <personFlow id="p_e_w" type="ped" begin="0" end="3600" personsPerHour="90" departPos="random"><walk from="e_in" to="w_out" arrivalPos="random"/></personFlow>
    <personFlow id="p_e_s" type="ped" begin="0" end="3600" personsPerHour="60" departPos="random"><walk from="e_in" to="s_out" arrivalPos="random"/></personFlow>
    <personFlow id="p_s_n" type="ped" begin="0" end="3600" personsPerHour="90" departPos="random"><walk from="s_in" to="n_out" arrivalPos="random"/></personFlow>
    <personFlow id="p_s_w" type="ped" begin="0" end="3600" personsPerHour="60" departPos="random"><walk from="s_in" to="w_out" arrivalPos="random"/></personFlow>
    <personFlow id="p_w_e" type="ped" begin="0" end="3600" personsPerHour="90" departPos="random"><walk from="w_in" to="e_out" arrivalPos="random"/></personFlow>
    <personFlow id="p_w_n" type="ped" begin="0" end="3600" personsPerHour="60" departPos="random"><walk from="w_in" to="n_out" arrivalPos="random"/></personFlow>
</routes>
