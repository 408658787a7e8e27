<?xml version="1.0"?>
<robot name="fuzz">
  <link name="l0"><visual><geometry><box size="0.02 0.02 0.02"/></geometry></visual></link>
  <link name="l1"><visual><geometry><box size="0.02 0.02 0.02"/></geometry></visual></link>
  <link name="l2"><visual><geometry><box size="0.02 0.02 0.02"/></geometry></visual></link>
  <link name="l3"><visual><geometry><box size="0.02 0.02 0.02"/></geometry></visual></link>
  <link name="l4"><visual><geometry><box size="0.02 0.02 0.02"/></geometry></visual></link>
  <link name="l5"><visual><geometry><box size="0.02 0.02 0.02"/></geometry></visual></link>
  <link name="l6"><visual><geometry><box size="0.02 0.02 0.02"/></geometry></visual></link>
  <link name="l7"><visual><geometry><box size="0.02 0.02 0.02"/></geometry></visual></link>
  <link name="l8"><visual><geometry><box size="0.02 0.02 0.02"/></geometry></visual></link>
  <link name="l9"><visual><geometry><box size="0.02 0.02 0.02"/></geometry></visual></link>
  <link name="l10"><visual><geometry><box size="0.02 0.02 0.02"/></geometry></visual></link>
  <link name="l11"><visual><geometry><box size="0.02 0.02 0.02"/></geometry></visual></link>
  <link name="l12"><visual><geometry><box size="0.02 0.02 0.02"/></geometry></visual></link>
  <link name="l13"><visual><geometry><box size="0.02 0.02 0.02"/></geometry></visual></link>
  <link name="l14"><visual><geometry><box size="0.02 0.02 0.02"/></geometry></visual></link>
  <link name="l15"><visual><geometry><box size="0.02 0.02 0.02"/></geometry></visual></link>
  <link name="l16"><visual><geometry><box size="0.02 0.02 0.02"/></geometry></visual></link>
  <link name="l17"><visual><geometry><box size="0.02 0.02 0.02"/></geometry></visual></link>
  <link name="l18"><visual><geometry><box size="0.02 0.02 0.02"/></geometry></visual></link>
  <link name="l19"><visual><geometry><box size="0.02 0.02 0.02"/></geometry></visual></link>
  <link name="l20"><visual><geometry><box size="0.02 0.02 0.02"/></geometry></visual></link>
  <link name="l21"><visual><geometry><box size="0.02 0.02 0.02"/></geometry></visual></link>
  <link name="l22"><visual><geometry><box size="0.02 0.02 0.02"/></geometry></visual></link>
  <link name="l23"><visual><geometry><box size="0.02 0.02 0.02"/></geometry></visual></link>
  <link name="l24"><visual><geometry><box size="0.02 0.02 0.02"/></geometry></visual></link>
  <link name="l25"><visual><geometry><box size="0.02 0.02 0.02"/></geometry></visual></link>
  <link name="l26"><visual><geometry><box size="0.02 0.02 0.02"/></geometry></visual></link>
  <link name="l27"><visual><geometry><box size="0.02 0.02 0.02"/></geometry></visual></link>
  <link name="l28"><visual><geometry><box size="0.02 0.02 0.02"/></geometry></visual></link>
  <link name="l29"><visual><geometry><box size="0.02 0.02 0.02"/></geometry></visual></link>
  <joint name="j0" type="continuous"><parent link="l0"/><child link="l1"/><origin xyz="0.02 0 0"/><axis xyz="0 0 1"/></joint>
  <joint name="j1" type="continuous"><parent link="l1"/><child link="l2"/><origin xyz="0.02 0 0"/><axis xyz="0 0 1"/><mimic joint="j0" multiplier="1.01"/></joint>
  <joint name="j2" type="continuous"><parent link="l2"/><child link="l3"/><origin xyz="0.02 0 0"/><axis xyz="0 0 1"/><mimic joint="j1" multiplier="1.01"/></joint>
  <joint name="j3" type="continuous"><parent link="l3"/><child link="l4"/><origin xyz="0.02 0 0"/><axis xyz="0 0 1"/><mimic joint="j2" multiplier="1.01"/></joint>
  <joint name="j4" type="continuous"><parent link="l4"/><child link="l5"/><origin xyz="0.02 0 0"/><axis xyz="0 0 1"/><mimic joint="j3" multiplier="1.01"/></joint>
  <joint name="j5" type="continuous"><parent link="l5"/><child link="l6"/><origin xyz="0.02 0 0"/><axis xyz="0 0 1"/><mimic joint="j4" multiplier="1.01"/></joint>
  <joint name="j6" type="continuous"><parent link="l6"/><child link="l7"/><origin xyz="0.02 0 0"/><axis xyz="0 0 1"/><mimic joint="j5" multiplier="1.01"/></joint>
  <joint name="j7" type="continuous"><parent link="l7"/><child link="l8"/><origin xyz="0.02 0 0"/><axis xyz="0 0 1"/><mimic joint="j6" multiplier="1.01"/></joint>
  <joint name="j8" type="continuous"><parent link="l8"/><child link="l9"/><origin xyz="0.02 0 0"/><axis xyz="0 0 1"/><mimic joint="j7" multiplier="1.01"/></joint>
  <joint name="j9" type="continuous"><parent link="l9"/><child link="l10"/><origin xyz="0.02 0 0"/><axis xyz="0 0 1"/><mimic joint="j8" multiplier="1.01"/></joint>
  <joint name="j10" type="continuous"><parent link="l10"/><child link="l11"/><origin xyz="0.02 0 0"/><axis xyz="0 0 1"/><mimic joint="j9" multiplier="1.01"/></joint>
  <joint name="j11" type="continuous"><parent link="l11"/><child link="l12"/><origin xyz="0.02 0 0"/><axis xyz="0 0 1"/><mimic joint="j10" multiplier="1.01"/></joint>
  <joint name="j12" type="continuous"><parent link="l12"/><child link="l13"/><origin xyz="0.02 0 0"/><axis xyz="0 0 1"/><mimic joint="j11" multiplier="1.01"/></joint>
  <joint name="j13" type="continuous"><parent link="l13"/><child link="l14"/><origin xyz="0.02 0 0"/><axis xyz="0 0 1"/><mimic joint="j12" multiplier="1.01"/></joint>
  <joint name="j14" type="continuous"><parent link="l14"/><child link="l15"/><origin xyz="0.02 0 0"/><axis xyz="0 0 1"/><mimic joint="j13" multiplier="1.01"/></joint>
  <joint name="j15" type="continuous"><parent link="l15"/><child link="l16"/><origin xyz="0.02 0 0"/><axis xyz="0 0 1"/><mimic joint="j14" multiplier="1.01"/></joint>
  <joint name="j16" type="continuous"><parent link="l16"/><child link="l17"/><origin xyz="0.02 0 0"/><axis xyz="0 0 1"/><mimic joint="j15" multiplier="1.01"/></joint>
  <joint name="j17" type="continuous"><parent link="l17"/><child link="l18"/><origin xyz="0.02 0 0"/><axis xyz="0 0 1"/><mimic joint="j16" multiplier="1.01"/></joint>
  <joint name="j18" type="continuous"><parent link="l18"/><child link="l19"/><origin xyz="0.02 0 0"/><axis xyz="0 0 1"/><mimic joint="j17" multiplier="1.01"/></joint>
  <joint name="j19" type="continuous"><parent link="l19"/><child link="l20"/><origin xyz="0.02 0 0"/><axis xyz="0 0 1"/><mimic joint="j18" multiplier="1.01"/></joint>
  <joint name="j20" type="continuous"><parent link="l20"/><child link="l21"/><origin xyz="0.02 0 0"/><axis xyz="0 0 1"/><mimic joint="j19" multiplier="1.01"/></joint>
  <joint name="j21" type="continuous"><parent link="l21"/><child link="l22"/><origin xyz="0.02 0 0"/><axis xyz="0 0 1"/><mimic joint="j20" multiplier="1.01"/></joint>
  <joint name="j22" type="continuous"><parent link="l22"/><child link="l23"/><origin xyz="0.02 0 0"/><axis xyz="0 0 1"/><mimic joint="j21" multiplier="1.01"/></joint>
  <joint name="j23" type="continuous"><parent link="l23"/><child link="l24"/><origin xyz="0.02 0 0"/><axis xyz="0 0 1"/><mimic joint="j22" multiplier="1.01"/></joint>
  <joint name="j24" type="continuous"><parent link="l24"/><child link="l25"/><origin xyz="0.02 0 0"/><axis xyz="0 0 1"/><mimic joint="j23" multiplier="1.01"/></joint>
  <joint name="j25" type="continuous"><parent link="l25"/><child link="l26"/><origin xyz="0.02 0 0"/><axis xyz="0 0 1"/><mimic joint="j24" multiplier="1.01"/></joint>
  <joint name="j26" type="continuous"><parent link="l26"/><child link="l27"/><origin xyz="0.02 0 0"/><axis xyz="0 0 1"/><mimic joint="j25" multiplier="1.01"/></joint>
  <joint name="j27" type="continuous"><parent link="l27"/><child link="l28"/><origin xyz="0.02 0 0"/><axis xyz="0 0 1"/><mimic joint="j26" multiplier="1.01"/></joint>
  <joint name="j28" type="continuous"><parent link="l28"/><child link="l29"/><origin xyz="0.02 0 0"/><axis xyz="0 0 1"/><mimic joint="j27" multiplier="1.01"/></joint>
</robot>
