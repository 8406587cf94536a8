# The Explorer hull of explorer_sp augmented with four cycloidal propellers (seed section 4.1):
# dive planes removed, CPs 1 m fore and aft of the CB in its horizontal plane, rotor axes
# athwartships. Everything not restated here is inherited from explorer_sp.
name: explorer_cp
extends: explorer_sp
description: >
  Explorer hull with screw propeller, four stern planes (cruciform) and four cycloidal propellers;
  dive planes removed (seed section 4.1, assumptions 1-7).

mass:
  displacement_kg: {value: 1432.7, source: "seed section 4.1 assumption 5: neutrally buoyant (displacement = Table 2 wet mass)"}
  cg_m: {value: [0.0, 0.0, 0.017], source: "seed section 4.1 assumption 4: CG over the CB in the horizontal plane, Table 2's 0.017 m below it"}

fins:
  - {name: upper_rudder,   channel: rudder,     position_m: [-1.91, 0.0, -0.375], normal: [0.0, -1.0, 0.0]}
  - {name: lower_rudder,   channel: rudder,     position_m: [-1.91, 0.0,  0.375], normal: [0.0, -1.0, 0.0]}
  - {name: port_elevator,  channel: elevator,   position_m: [-1.91, -0.375, 0.0], normal: [0.0, 0.0, 1.0]}
  - {name: stbd_elevator,  channel: elevator,   position_m: [-1.91,  0.375, 0.0], normal: [0.0, 0.0, 1.0]}

cps:
  - {name: cp1, position_m: [1.0, -0.56, 0.0], spin: 1}
  - {name: cp2, position_m: [1.0,  0.56, 0.0], spin: -1}
  - {name: cp3, position_m: [-1.0, -0.56, 0.0], spin: -1}
  - {name: cp4, position_m: [-1.0,  0.56, 0.0], spin: 1}
cp_positions_source: >
  seed section 4.1 and paper_targets.yaml: CP1 front-port, CP2 front-starboard, CP3 aft-port,
  CP4 aft-starboard, 1 m fore and aft of the CB in its horizontal plane; the lateral offset
  (0.56 m) is an estimate: hull radius 0.345 m plus half the 7 in blade span and a clearance.
  Diagonal pairs (1,4) and (2,3) spin in opposite senses (seed section 2.1); spin +1 is
  right-handed about body +y. The CP's own inertia and buoyancy are neglected (assumption 7).
