# Default product model: tractor + rear three-point linkage + rigid rear-mounted implement
# (paper §3.2, Fig. 2, coupled as in §4.3). Sources: [P] paper, [S]/[M]/[D] as tagged in
# hitch-and-implement-data.md ("data file"), [own] our choice where no source gives a number.
# Linkage local frame: x forward, y left, z up, origin on the ground under the coupling
# node P (x_P = -1.41 m from the frame CoG, at the CoG height of tractor.yaml).
include: tractor.yaml
name: rear_mounted
description: Tractor with a 1600 kg rotary harrow on the rear three-point linkage (Cat 3)

substructures:
  rear_machine:
    type: rear_linkage
    category: cat3            # ~100 kW, 8 t tractors usually carry Cat 3/3N links [M data file]
    material: steel
    joints: pinned            # balls and pins: a mechanism locked by the lift rods, top link and
                              # stabilisers, as a real linkage (models.rear_linkage docstring)
    max_element_length: 0.25  # m: 3-5 elements per member (modes converged, test_paper.py)
    damping: {model: modal, zeta: 0.02}   # ratio of every mode on a rigid support [M own:
                              # bolted/pinned steel structures 0.01-0.05]; see models.building_blocks
    lower_link:
      pivot: [0.0, 0.28, 0.475]   # m, left pivot P2 (P3 mirrored): x = 0, i.e. b = 0.25 m behind
                              # the rear axle [P]; y = 560/2 mm (Cat 3 pivot spacing 480-635 mm
                              # [S Lemken]); z = rear-axle centre 0.85 m [own] - 0.375 m
                              # (pivots 0.30-0.45 m below the axle centre [M])
      length: 1.00            # m, pivot to ball, Cat 3 0.90-1.10 m [M]
      hitch_height: 0.45      # m, lower hitch points at working height 0.4-0.5 m [M]
      section: {shape: rectangle, b: 0.035, h: 0.100}   # m, forged flat on edge,
                              # Cat 3 30-40 x 90-110 mm [M]
    top_link:
      pivot_height: 1.05      # m, tractor top-link pin 0.20 m above the axle centre [own]
      length: 0.75            # m, Cat 3 0.60-0.90 m [M]
      section: {shape: tube, d: 0.065, t: 0.008}   # m, Cat 3 tube 60-70 mm [M], wall 6-8 mm [M]
    lift_rod:
      at: 0.50                # fraction of the lower link from its pivot [own]
      length: 0.70            # m, 0.6-0.8 m [M]
      section: {shape: solid, d: 0.035}   # m, solid 30-40 mm [M]
    stabiliser:
      at: 0.70                # fraction of the lower link from its pivot [own]
      anchor: [0.05, 0.60, 0.50]  # m, left anchor P6 on the axle housing, 0.20 m behind the axle
                              # centre, 0.60 m out, 0.50 m high [own]
      section: {shape: solid, d: 0.040}   # m, solid 35-45 mm [M]
    lift_arm:                 # the lift: rockshaft + lift arms driven by two external cylinders
      model: hydraulic        # hydraulic: locked oil columns (README "Lift hydraulics");
                              # steel: lift-arm ends fixed to the frame (rear_mounted_steel.yaml)
      rockshaft: [0.10, 1.20] # m, rockshaft axis (x, z) [own]: on the rear-axle housing, 0.15 m
                              # behind and 0.35 m above the axle centre; lift arms 0.59 m to the
                              # lift-rod tops P4/P5
      inertia: 6.0            # kg m^2 about the axis [own]: two 25 kg cast arms (m L^2 / 3) and
                              # the rockshaft
      cylinder:
        anchor: [-0.10, 0.45, 0.55]   # m, left lower eye on a bracket of the axle housing [own]
        at: 0.40              # upper eye at 0.40 of the arm from the axis [own]: lever 0.24 m
      hydraulic:              # one cylinder; sources as in front_mounted.yaml ([H], [O], [N]) and
                              # [B] a tractor workshop-manual excerpt (allstatusforwhatsapp.
                              # blogspot.com, "Rear hitch mechanism"): lift cylinders of 95 or
                              # 105 mm bore depending on the model
        bore: 0.095           # m [B]: the smaller of the two, for a ~100 kW tractor; two at
                              # 190 bar lift 5.5 t at the hitch points in this pose [FE statics]
        rod: 0.050            # m [own]
        loaded_side: piston   # the cylinders push the arms up
        stroke: 0.150         # m [own]: ~0.75 m of hitch travel through the lever ratios (arm
                              # 0.59 / lever 0.24, lift rod at half the lower link)
        closed_length: 0.530  # m pin to pin, retracted [own]: stroke + 0.38 m. The geometry puts
                              # the eyes 0.636 m apart (hitch points 0.45 m, the modelled pose):
                              # 0.106 m out, piston chamber 0.75 L
        dead_volume: 1.0e-4   # m^3 [own]: ports and the lift-valve block on the housing (0.1 L)
        hose: {length: 0.8, bore: 0.0125, shared_by: 1}   # [own]: 0.8 m DN12 from the valve block
                              # to each cylinder (0.10 L)
        oil_bulk_modulus: 1.58e+9  # Pa [O, own]: 1.6 GPa as front_mounted.yaml, less 1.4 % for
                              # 0.5 % free air at the 65 bar the harrow holds
        hose_wall_modulus: 3.0e+8  # Pa [N, own], as front_mounted.yaml
        loss_factor: 0.10     # [own], as front_mounted.yaml
        steel: {rod_length: 0.35, barrel_length: 0.45, barrel_wall: 0.010}   # m [own]: rod and
                              # barrel in series with the oil (8 % of the compliance: short column)
        mass_ends: [14.0, 6.0]    # kg [own]: barrel on the housing, rod and piston on the arm
    implement:
      name: 3 m rotary harrow with packer
      mass: 1600.0            # kg, 1300-1900 kg (1600) [M data file]
      cog_behind_hitch: 0.75  # m behind the lower hitch balls, 0.6-0.9 m [M]
      cog_height: 0.60        # m above ground, 0.5-0.7 m [M]
      inertia: [1333.0, 433.0, 1500.0]   # kg m^2 roll/pitch/yaw about O: 3.0 x 1.5 x 1.0 m box [D]
    hold: [x, y, rx, rz]      # P DoFs held: the tractor model is planar (no surge/sway/roll/yaw)
    labels:                   # what each parameter is, in words (reports)
      implement.mass: implement mass
      lift_arm.hydraulic.oil_bulk_modulus: lift hydraulics oil stiffness (bulk modulus)

couplings:                    # the linkage's coupling node on the tractor frame point P
  - [rear_machine.P.z, tractor.P.z]
  - [rear_machine.P.ry, tractor.P.ry]

inputs:                       # merged by name with tractor.yaml's front_wheel, rear_wheel
  - name: hitch
    topic: hitch/wrench
    msg_type: geometry_msgs/msg/WrenchStamped
    quantity: force           # N, N m at the implement CoG O
    channels: [{field: wrench.force.z, dof: rear_machine.O.z},
               {field: wrench.force.x, dof: rear_machine.O.x},
               {field: wrench.torque.y, dof: rear_machine.O.ry}]
