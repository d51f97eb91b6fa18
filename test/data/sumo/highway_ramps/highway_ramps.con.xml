<!-- Which lane goes where. Without this file netconvert would guess; with it the
     acceleration lane (merge lane 0) has no successor (it ends at merge_end) and the
     deceleration lane (diverge lane 0) is the only way onto the off-ramp. -->
<connections>
    <connection from="approach" to="merge" fromLane="0" toLane="1"/>
    <connection from="approach" to="merge" fromLane="1" toLane="2"/>
    <connection from="on_ramp" to="merge" fromLane="0" toLane="0"/>
    <connection from="merge" to="mid" fromLane="1" toLane="0"/>
    <connection from="merge" to="mid" fromLane="2" toLane="1"/>
    <connection from="mid" to="diverge" fromLane="0" toLane="1"/>
    <connection from="mid" to="diverge" fromLane="1" toLane="2"/>
    <connection from="diverge" to="off_ramp" fromLane="0" toLane="0"/>
    <connection from="diverge" to="main_out" fromLane="1" toLane="0"/>
    <connection from="diverge" to="main_out" fromLane="2" toLane="1"/>
</connections>
