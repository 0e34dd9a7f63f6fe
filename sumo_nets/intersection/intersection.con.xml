<?xml version="1.0" encoding="UTF-8"?>
<connections>
    <!-- from n: lane 1 right+straight, lane 2 straight, lane 3 left only -->
    <connection from="n_approach" to="n_in" fromLane="1" toLane="1"/>
    <connection from="n_approach" to="n_in" fromLane="2" toLane="2"/>
    <connection from="n_approach" to="n_in" fromLane="2" toLane="3"/>
    <connection from="n_in" to="w_out" fromLane="1" toLane="1"/>
    <connection from="n_in" to="s_out" fromLane="1" toLane="1"/>
    <connection from="n_in" to="s_out" fromLane="2" toLane="2"/>
    <connection from="n_in" to="e_out" fromLane="3" toLane="2"/>
    <connection from="n_out" to="n_exit" fromLane="1" toLane="1"/>
    <connection from="n_out" to="n_exit" fromLane="2" toLane="2"/>
    <!-- from e: lane 1 right+straight, lane 2 straight, lane 3 left only -->
    <connection from="e_approach" to="e_in" fromLane="1" toLane="1"/>
    <connection from="e_approach" to="e_in" fromLane="2" toLane="2"/>
    <connection from="e_approach" to="e_in" fromLane="2" toLane="3"/>
    <connection from="e_in" to="n_out" fromLane="1" toLane="1"/>
    <connection from="e_in" to="w_out" fromLane="1" toLane="1"/>
    <connection from="e_in" to="w_out" fromLane="2" toLane="2"/>
    <connection from="e_in" to="s_out" fromLane="3" toLane="2"/>
    <connection from="e_out" to="e_exit" fromLane="1" toLane="1"/>
    <connection from="e_out" to="e_exit" fromLane="2" toLane="2"/>
    <!-- from s: lane 1 right+straight, lane 2 straight, lane 3 left only -->
    <connection from="s_approach" to="s_in" fromLane="1" toLane="1"/>
    <connection from="s_approach" to="s_in" fromLane="2" toLane="2"/>
    <connection from="s_approach" to="s_in" fromLane="2" toLane="3"/>
    <connection from="s_in" to="e_out" fromLane="1" toLane="1"/>
    <connection from="s_in" to="n_out" fromLane="1" toLane="1"/>
    <connection from="s_in" to="n_out" fromLane="2" toLane="2"/>
    <connection from="s_in" to="w_out" fromLane="3" toLane="2"/>
    <connection from="s_out" to="s_exit" fromLane="1" toLane="1"/>
    <connection from="s_out" to="s_exit" fromLane="2" toLane="2"/>
    <!-- from w: lane 1 right+straight, lane 2 straight, lane 3 left only -->
    <connection from="w_approach" to="w_in" fromLane="1" toLane="1"/>
    <connection from="w_approach" to="w_in" fromLane="2" toLane="2"/>
    <connection from="w_approach" to="w_in" fromLane="2" toLane="3"/>
    <connection from="w_in" to="s_out" fromLane="1" toLane="1"/>
    <connection from="w_in" to="e_out" fromLane="1" toLane="1"/>
    <connection from="w_in" to="e_out" fromLane="2" toLane="2"/>
    <connection from="w_in" to="n_out" fromLane="3" toLane="2"/>
    <connection from="w_out" to="w_exit" fromLane="1" toLane="1"/>
    <connection from="w_out" to="w_exit" fromLane="2" toLane="2"/>
    <!-- pedestrian crossings over every arm at C -->
    <crossing node="C" edges="n_in n_out" width="4.0"/>
    <crossing node="C" edges="e_in e_out" width="4.0"/>
    <crossing node="C" edges="s_in s_out" width="4.0"/>
    <crossing node="C" edges="w_in w_out" width="4.0"/>
</connections>
