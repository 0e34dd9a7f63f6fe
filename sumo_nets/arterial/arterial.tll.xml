<?xml version="1.0" encoding="UTF-8"?>
<!-- Fixed-time programs, cycle 80 s: corridor 45 s green (left turns permissive, "g"), side streets 25 s,
     3 s yellow and 2 s all-red after each. Offsets stagger the three signals. Link order as netconvert
     builds it: indices 0-2 and 7-9 side streets, 3-6 and 10-13 corridor. -->
<tlLogics>
    <tlLogic id="j1" type="static" programID="0" offset="0">
        <phase duration="45" state="rrrGGGgrrrGGGg"/>
        <phase duration="3"  state="rrryyyyrrryyyy"/>
        <phase duration="2"  state="rrrrrrrrrrrrrr"/>
        <phase duration="25" state="GGgrrrrGGgrrrr"/>
        <phase duration="3"  state="yyyrrrryyyrrrr"/>
        <phase duration="2"  state="rrrrrrrrrrrrrr"/>
    </tlLogic>
    <tlLogic id="j2" type="static" programID="0" offset="25">
        <phase duration="45" state="rrrGGGgrrrGGGg"/>
        <phase duration="3"  state="rrryyyyrrryyyy"/>
        <phase duration="2"  state="rrrrrrrrrrrrrr"/>
        <phase duration="25" state="GGgrrrrGGgrrrr"/>
        <phase duration="3"  state="yyyrrrryyyrrrr"/>
        <phase duration="2"  state="rrrrrrrrrrrrrr"/>
    </tlLogic>
    <tlLogic id="j3" type="static" programID="0" offset="50">
        <phase duration="45" state="rrrGGGgrrrGGGg"/>
        <phase duration="3"  state="rrryyyyrrryyyy"/>
        <phase duration="2"  state="rrrrrrrrrrrrrr"/>
        <phase duration="25" state="GGgrrrrGGgrrrr"/>
        <phase duration="3"  state="yyyrrrryyyrrrr"/>
        <phase duration="2"  state="rrrrrrrrrrrrrr"/>
    </tlLogic>
</tlLogics>
