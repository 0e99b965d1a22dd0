# Tractor + single-axle trailed machine on the hitch (paper §3.4, Fig. 4). Sources: [P] paper,
# [S]/[M]/[D] as tagged in hitch-and-implement-data.md ("data file"), [own] our choice.
# Local frame: x forward, y left, z up, origin on the ground under the coupling node P
# (x_P = -1.41 m from the frame CoG, at the CoG height of tractor.yaml).
include: tractor.yaml
name: trailed
description: Tractor towing a 2.8 t single-axle manure spreader (empty) on a ball hitch

substructures:
  trailed:
    type: trailed
    material: steel
    max_element_length: 0.40  # m: 2-4 elements per member (frame modes converged)
    damping: {model: modal, zeta: 0.02}   # ratio of every mode on a rigid support [M own:
                              # bolted/pinned steel structures 0.01-0.05]; see models.building_blocks
    hitch:
      height: 0.45            # m, hitch point under P, at lower-hitch working height [own]
      joint: ball             # piton-fix / K80 ball (ISO 24347) [S/M]: forces, no moments
    drawbar:
      length: 1.60            # m, eye to the front cross-member [own]
      rise: 0.35              # m, the frame sits 0.80 m high [own]
      section: {shape: rhs, b: 0.150, h: 0.150, t: 0.010}   # m, drawbar RHS 120x120x8 to
                              # 150x150x10 mm [M data file], upper end
    frame:
      length: 4.00            # m, side rails [own, spreader ~5.6 m overall]
      half_width: 0.50        # m, rails 1.0 m apart [own]
      section: {shape: rhs, b: 0.120, h: 0.120, t: 0.008}   # m, lower end of the RHS range [M]
    axle:
      behind_hitch: 4.20      # m: body CoG 3.6 m behind the hitch gives a 14 % static drawbar
                              # load (10-20 % of gross [M data file])
      section: {shape: solid, d: 0.090}   # m, axle beam [own]
    body_mass: 2400.0         # kg lumped on the rails: 2.8 t net spreader [S manufacturer] minus
                              # ~0.4 t of frame steel modelled by the beams [D]
    k5: 2.0e+5                # N/m, wheels [P §4]; soft for a 15-25 kN wheel load (400-800 kN/m
                              # typical [D/M data file]) but kept: it is the paper's value
    c5: 2347.0                # N s/m [P §4]; zeta ~ 0.055 with the ~2.3 t on the axle [D]
    hold: [x, y, rx, rz]      # P DoFs held: the tractor model is planar
    hold_axle: [y, rx, rz]    # sway/roll/yaw of the machine held at D: planar wheel model [P]
    labels:                   # what each parameter is, in words (reports)
      body_mass: trailer body mass
      k5: trailer tyres
      c5: trailer tyre damping

reduction:
  method: craig_bampton
  n_modes: 15                 # the paper's 10 (§4.3) is for the linkages; the trailer frame needs
                              # 15 for the coupled modes to match the full model to 0.1 % < 50 Hz

couplings:
  - [trailed.P.z, tractor.P.z]
  - [trailed.P.ry, tractor.P.ry]

inputs:
  - name: trailer_wheel
    topic: trailer_wheel/accel
    msg_type: sensor_msgs/msg/Imu
    quantity: ground_acceleration     # m/s^2 of the ground under the trailer wheels
    channels: [{field: linear_acceleration.z, dof: trailed.zT}]
