<?xml version="1.0" encoding="UTF-8"?>
<!-- Grid demand: from every fringe entry a straight-across flow and two turning flows (to fringes on the
     perpendicular sides; SUMO routes them on the shortest path, so they turn at one or two junctions),
     plus a few trucks. -->
<routes>
    <vType id="car" vClass="passenger" length="4.5" minGap="2.5" accel="2.6" decel="4.5" sigma="0.5" speedDev="0.1"/>
    <vType id="truck" vClass="truck" length="10.0" minGap="3.0" accel="1.3" decel="4.0" sigma="0.5" maxSpeed="25.0" speedDev="0.05"/>

    <flow id="bottom0A0_straight" type="car" begin="0" end="3600" vehsPerHour="70" from="bottom0A0" to="A3top0" departLane="best" departSpeed="max"/>
    <flow id="bottom0A0_turn_right" type="car" begin="0" end="3600" vehsPerHour="45" from="bottom0A0" to="D1right1" departLane="best" departSpeed="max"/>
    <flow id="bottom0A0_turn_left" type="car" begin="0" end="3600" vehsPerHour="45" from="bottom0A0" to="A2left2" departLane="best" departSpeed="max"/>
    <flow id="bottom0A0_truck" type="truck" begin="0" end="3600" vehsPerHour="10" from="bottom0A0" to="B3top1" departLane="best" departSpeed="max"/>
    <flow id="bottom1B0_straight" type="car" begin="0" end="3600" vehsPerHour="70" from="bottom1B0" to="B3top1" departLane="best" departSpeed="max"/>
    <flow id="bottom1B0_turn_right" type="car" begin="0" end="3600" vehsPerHour="45" from="bottom1B0" to="D2right2" departLane="best" departSpeed="max"/>
    <flow id="bottom1B0_turn_left" type="car" begin="0" end="3600" vehsPerHour="45" from="bottom1B0" to="A3left3" departLane="best" departSpeed="max"/>
    <flow id="bottom1B0_truck" type="truck" begin="0" end="3600" vehsPerHour="10" from="bottom1B0" to="C3top2" departLane="best" departSpeed="max"/>
    <flow id="bottom2C0_straight" type="car" begin="0" end="3600" vehsPerHour="70" from="bottom2C0" to="C3top2" departLane="best" departSpeed="max"/>
    <flow id="bottom2C0_turn_right" type="car" begin="0" end="3600" vehsPerHour="45" from="bottom2C0" to="D3right3" departLane="best" departSpeed="max"/>
    <flow id="bottom2C0_turn_left" type="car" begin="0" end="3600" vehsPerHour="45" from="bottom2C0" to="A0left0" departLane="best" departSpeed="max"/>
    <flow id="bottom2C0_truck" type="truck" begin="0" end="3600" vehsPerHour="10" from="bottom2C0" to="D3top3" departLane="best" departSpeed="max"/>
    <flow id="bottom3D0_straight" type="car" begin="0" end="3600" vehsPerHour="70" from="bottom3D0" to="D3top3" departLane="best" departSpeed="max"/>
    <flow id="bottom3D0_turn_right" type="car" begin="0" end="3600" vehsPerHour="45" from="bottom3D0" to="D0right0" departLane="best" departSpeed="max"/>
    <flow id="bottom3D0_turn_left" type="car" begin="0" end="3600" vehsPerHour="45" from="bottom3D0" to="A1left1" departLane="best" departSpeed="max"/>
    <flow id="bottom3D0_truck" type="truck" begin="0" end="3600" vehsPerHour="10" from="bottom3D0" to="A3top0" departLane="best" departSpeed="max"/>
    <flow id="left0A0_straight" type="car" begin="0" end="3600" vehsPerHour="70" from="left0A0" to="D0right0" departLane="best" departSpeed="max"/>
    <flow id="left0A0_turn_top" type="car" begin="0" end="3600" vehsPerHour="45" from="left0A0" to="B3top1" departLane="best" departSpeed="max"/>
    <flow id="left0A0_turn_bottom" type="car" begin="0" end="3600" vehsPerHour="45" from="left0A0" to="C0bottom2" departLane="best" departSpeed="max"/>
    <flow id="left0A0_truck" type="truck" begin="0" end="3600" vehsPerHour="10" from="left0A0" to="D1right1" departLane="best" departSpeed="max"/>
    <flow id="left1A1_straight" type="car" begin="0" end="3600" vehsPerHour="70" from="left1A1" to="D1right1" departLane="best" departSpeed="max"/>
    <flow id="left1A1_turn_top" type="car" begin="0" end="3600" vehsPerHour="45" from="left1A1" to="C3top2" departLane="best" departSpeed="max"/>
    <flow id="left1A1_turn_bottom" type="car" begin="0" end="3600" vehsPerHour="45" from="left1A1" to="D0bottom3" departLane="best" departSpeed="max"/>
    <flow id="left1A1_truck" type="truck" begin="0" end="3600" vehsPerHour="10" from="left1A1" to="D2right2" departLane="best" departSpeed="max"/>
    <flow id="left2A2_straight" type="car" begin="0" end="3600" vehsPerHour="70" from="left2A2" to="D2right2" departLane="best" departSpeed="max"/>
    <flow id="left2A2_turn_top" type="car" begin="0" end="3600" vehsPerHour="45" from="left2A2" to="D3top3" departLane="best" departSpeed="max"/>
    <flow id="left2A2_turn_bottom" type="car" begin="0" end="3600" vehsPerHour="45" from="left2A2" to="A0bottom0" departLane="best" departSpeed="max"/>
    <flow id="left2A2_truck" type="truck" begin="0" end="3600" vehsPerHour="10" from="left2A2" to="D3right3" departLane="best" departSpeed="max"/>
    <flow id="left3A3_straight" type="car" begin="0" end="3600" vehsPerHour="70" from="left3A3" to="D3right3" departLane="best" departSpeed="max"/>
    <flow id="left3A3_turn_top" type="car" begin="0" end="3600" vehsPerHour="45" from="left3A3" to="A3top0" departLane="best" departSpeed="max"/>
    <flow id="left3A3_turn_bottom" type="car" begin="0" end="3600" vehsPerHour="45" from="left3A3" to="B0bottom1" departLane="best" departSpeed="max"/>
    <flow id="left3A3_truck" type="truck" begin="0" end="3600" vehsPerHour="10" from="left3A3" to="D0right0" departLane="best" departSpeed="max"/>
    <flow id="right0D0_straight" type="car" begin="0" end="3600" vehsPerHour="70" from="right0D0" to="A0left0" departLane="best" departSpeed="max"/>
    <flow id="right0D0_turn_bottom" type="car" begin="0" end="3600" vehsPerHour="45" from="right0D0" to="B0bottom1" departLane="best" departSpeed="max"/>
    <flow id="right0D0_turn_top" type="car" begin="0" end="3600" vehsPerHour="45" from="right0D0" to="C3top2" departLane="best" departSpeed="max"/>
    <flow id="right0D0_truck" type="truck" begin="0" end="3600" vehsPerHour="10" from="right0D0" to="A1left1" departLane="best" departSpeed="max"/>
    <flow id="right1D1_straight" type="car" begin="0" end="3600" vehsPerHour="70" from="right1D1" to="A1left1" departLane="best" departSpeed="max"/>
    <flow id="right1D1_turn_bottom" type="car" begin="0" end="3600" vehsPerHour="45" from="right1D1" to="C0bottom2" departLane="best" departSpeed="max"/>
    <flow id="right1D1_turn_top" type="car" begin="0" end="3600" vehsPerHour="45" from="right1D1" to="D3top3" departLane="best" departSpeed="max"/>
    <flow id="right1D1_truck" type="truck" begin="0" end="3600" vehsPerHour="10" from="right1D1" to="A2left2" departLane="best" departSpeed="max"/>
    <flow id="right2D2_straight" type="car" begin="0" end="3600" vehsPerHour="70" from="right2D2" to="A2left2" departLane="best" departSpeed="max"/>
    <flow id="right2D2_turn_bottom" type="car" begin="0" end="3600" vehsPerHour="45" from="right2D2" to="D0bottom3" departLane="best" departSpeed="max"/>
    <flow id="right2D2_turn_top" type="car" begin="0" end="3600" vehsPerHour="45" from="right2D2" to="A3top0" departLane="best" departSpeed="max"/>
    <flow id="right2D2_truck" type="truck" begin="0" end="3600" vehsPerHour="10" from="right2D2" to="A3left3" departLane="best" departSpeed="max"/>
    <flow id="right3D3_straight" type="car" begin="0" end="3600" vehsPerHour="70" from="right3D3" to="A3left3" departLane="best" departSpeed="max"/>
    <flow id="right3D3_turn_bottom" type="car" begin="0" end="3600" vehsPerHour="45" from="right3D3" to="A0bottom0" departLane="best" departSpeed="max"/>
    <flow id="right3D3_turn_top" type="car" begin="0" end="3600" vehsPerHour="45" from="right3D3" to="B3top1" departLane="best" departSpeed="max"/>
    <flow id="right3D3_truck" type="truck" begin="0" end="3600" vehsPerHour="10" from="right3D3" to="A0left0" departLane="best" departSpeed="max"/>
    <flow id="top0A3_straight" type="car" begin="0" end="3600" vehsPerHour="70" from="top0A3" to="A0bottom0" departLane="best" departSpeed="max"/>
    <flow id="top0A3_turn_left" type="car" begin="0" end="3600" vehsPerHour="45" from="top0A3" to="A1left1" departLane="best" departSpeed="max"/>
    <flow id="top0A3_turn_right" type="car" begin="0" end="3600" vehsPerHour="45" from="top0A3" to="D2right2" departLane="best" departSpeed="max"/>
    <flow id="top0A3_truck" type="truck" begin="0" end="3600" vehsPerHour="10" from="top0A3" to="B0bottom1" departLane="best" departSpeed="max"/>
    <flow id="top1B3_straight" type="car" begin="0" end="3600" vehsPerHour="70" from="top1B3" to="B0bottom1" departLane="best" departSpeed="max"/>
    <flow id="top1B3_turn_left" type="car" begin="0" end="3600" vehsPerHour="45" from="top1B3" to="A2left2" departLane="best" departSpeed="max"/>
    <flow id="top1B3_turn_right" type="car" begin="0" end="3600" vehsPerHour="45" from="top1B3" to="D3right3" departLane="best" departSpeed="max"/>
    <flow id="top1B3_truck" type="truck" begin="0" end="3600" vehsPerHour="10" from="top1B3" to="C0bottom2" departLane="best" departSpeed="max"/>
    <flow id="top2C3_straight" type="car" begin="0" end="3600" vehsPerHour="70" from="top2C3" to="C0bottom2" departLane="best" departSpeed="max"/>
    <flow id="top2C3_turn_left" type="car" begin="0" end="3600" vehsPerHour="45" from="top2C3" to="A3left3" departLane="best" departSpeed="max"/>
    <flow id="top2C3_turn_right" type="car" begin="0" end="3600" vehsPerHour="45" from="top2C3" to="D0right0" departLane="best" departSpeed="max"/>
    <flow id="top2C3_truck" type="truck" begin="0" end="3600" vehsPerHour="10" from="top2C3" to="D0bottom3" departLane="best" departSpeed="max"/>
    <flow id="top3D3_straight" type="car" begin="0" end="3600" vehsPerHour="70" from="top3D3" to="D0bottom3" departLane="best" departSpeed="max"/>
    <flow id="top3D3_turn_left" type="car" begin="0" end="3600" vehsPerHour="45" from="top3D3" to="A0left0" departLane="best" departSpeed="max"/>
    <flow id="top3D3_turn_right" type="car" begin="0" end="3600" vehsPerHour="45" from="top3D3" to="D1right1" departLane="best" departSpeed="max"/>
    <flow id="top3D3_truck" type="truck" begin="0" end="3600" vehsPerHour="10" from="top3D3" to="A0bottom0" departLane="best" departSpeed="max"/>
</routes>
