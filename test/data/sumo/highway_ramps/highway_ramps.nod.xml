<nodes>
    <node id="start" x="0.00" y="-3.75" type="dead_end"/>
    <node id="merge" x="391.31" y="-54.76" type="priority"/>
    <node id="merge_end" x="597.29" y="-193.25" type="priority"/>
    <node id="diverge" x="1143.48" y="-330.78" type="priority"/>
    <node id="split" x="1312.43" y="-223.07" type="priority"/>
    <node id="end" x="1646.28" y="-2.74" type="dead_end"/>
    <node id="ramp_in" x="150.00" y="-60.00" type="dead_end"/>
    <node id="ramp_out" x="1515.84" y="-168.20" type="dead_end"/>
</nodes>
