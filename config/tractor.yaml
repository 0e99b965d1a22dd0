# Tractor alone: the paper's 4-DoF lumped model (§3.1, Fig. 1) with the values of §4.
# Inputs: vertical ground accelerations under the front and rear wheels; outputs: seat vertical,
# seat fore-aft (from the pitch) and the floor under the seat (see outputs: below).
# Sources: [P] the paper; [S]/[M]/[D] as tagged in hitch-and-implement-data.md ("data file").
# Positions are signed, from the frame CoG, x forward (vibtx_ros.dynamics.models docstring).
# Two paper contradictions are resolved in vibtx_ros/dynamics/models/tractor.py:
#   * P is the REAR coupling point and A the FRONT one (§3.2-3.4, Figs 6-10; §3.1 swaps them);
#   * l2 = 1.68 m is the FRONT axle and l3 = 1.16 m the REAR axle distance (Fig. 5 peaks at
#     ~1.5 Hz front / ~2 Hz rear, and the 40/60 front/rear weight split of the data file).
include: common.yaml
name: tractor
description: Lumped 4-DoF tractor (paper 3.1), wheel ground motion to seat acceleration

tractor_geometry:
  cog_height: 1.00        # m above ground, frame CoG [M, own estimate: rear axle centre ~0.85 m
                          # on 650/65R38 tyres, CoG a little above it]; the linkage coupling
                          # nodes P, A sit at this height (not used by the planar tractor)

substructures:
  tractor:
    type: tractor
    m1: 88.0              # kg, seat + operator [P §4]
    m2: 7655.0            # kg, tractor frame [P §4]
    I2: 15938.0           # kg m^2, frame pitch inertia [P §4; printed "kg/m^3", a unit typo]
    m3: 900.0             # kg, front axle [P §4]
    k1: 16.0e+3           # N/m, seat suspension [P §4]
    k2: 894.0e+3          # N/m, rear tyres (no rear suspension) [P §4]
    k3: 640.0e+3          # N/m, front-axle suspension [P §4]
    k4: 748.0e+3          # N/m, front tyres [P §4]
    # Damping: not in the paper. c = 2 zeta sqrt(k m) with the static mass each element
    # carries (lever rule, models.tractor.carried_masses) [D]:
    c1: 712.0             # N s/m, zeta = 0.30 on m1 = 88 kg; seats 0.2-0.4, ISO 5007-type
                          # seats imply >= 0.3 [M data file]
    c2: 8967.0            # N s/m, zeta = 0.07 on 4589 kg over the rear axle; tyres 0.04-0.10
                          # [M data file, Lines 1991], and the paper's own c5 gives 0.07
    c3: 17971.0           # N s/m, zeta = 0.20 on 3154 kg over the front axle [M, assumption:
                          # hydropneumatic axle suspension, between tyre and seat values]
    c4: 7709.0            # N s/m, zeta = 0.07 on 4054 kg (3154 kg + m3) on the front tyres
    x_seat: -0.28         # m, l1 [P §4] behind the CoG: 0.88 m ahead of the rear axle, where a
                          # cab seat sits (the paper gives no side; Fig. 5 holds for both)
    x_front_axle: 1.68    # m, l2 [P §4] = front axle (see header)
    x_rear_axle: -1.16    # m, l3 [P §4] = rear axle; 1.68 / 2.84 = 59 % rear [S 40/60 split]
    x_A: 1.93             # m, front coupling point A, a = 0.25 m ahead of the front axle [P §4]
    x_P: -1.41            # m, rear coupling point P, b = 0.25 m behind the rear axle [P §4];
                          # lower-link pivots sit 0.15-0.35 m behind the axle [M data file]
    labels:               # what each parameter is, in a service engineer's words (reports)
      m1: seat and operator mass
      m2: tractor frame mass
      I2: tractor frame pitch inertia
      m3: front axle mass
      k1: seat spring
      c1: seat damper
      k2: rear tyres
      c2: rear tyre damping
      k3: front axle suspension spring
      c3: front axle suspension damper
      k4: front tyres
      c4: front tyre damping

couplings: []

reduction:
  method: craig_bampton
  n_modes: 10             # fixed-interface modes per FE substructure [P §4.3]

inputs:
  - name: front_wheel
    topic: front_wheel/accel
    msg_type: sensor_msgs/msg/Imu
    quantity: ground_acceleration     # m/s^2 of the ground under the front wheels
    channels: [{field: linear_acceleration.z, dof: tractor.zF}]
  - name: rear_wheel
    topic: rear_wheel/accel
    msg_type: sensor_msgs/msg/Imu
    quantity: ground_acceleration     # m/s^2 of the ground under the rear wheels
    channels: [{field: linear_acceleration.z, dof: tractor.zR}]

# Outputs (vibtx_ros.dynamics.output_quantities): accelerations in the vehicle frame, REP 103
# (x forward, y left, z up). The frame pitch th2 is a right-handed rotation about +y, so a
# positive th2 lowers the nose: a frame point at (x, z) from the frame CoG moves by
# dz = z2 - x th2, dx = z th2 (models/tractor.py: z(x) = z2 - x th2). The first output is the
# seat's vertical (the analysis, the exposure and `output` use it).
# Lateral (y) is NOT predicted: this is a pitch-plane model (no roll, no lateral DoF); the
# prediction marks y unknown, and a seat IMU's y can be measured only.
outputs:
  - name: seat                        # seat vertical, the seat mass (on its vertical suspension)
    dof: tractor.z1
    axis: z
    topic: seat/accel_predicted
    measured_topic: seat/accel
    msg_type: sensor_msgs/msg/Imu
    field: linear_acceleration.z
  - name: seat_fore_aft               # seat fore-aft = h th2'': the frame's pitch at the seat's
    quantity: rigid_point_acceleration  # height (the seat suspension is vertical: rigid in x);
    axis: x                           # no surge DoF in the lumped tractor, so pitch only
    body: {heave: tractor.z2, pitch: tractor.th2}
    point: {x: -0.28, z: 0.90}        # m from the frame CoG: x = x_seat [P §4]; z = h, the seat
                                      # index point's height above the pitch axis (the CoG,
                                      # cog_height 1.00 m): an ASSUMPTION [M, own estimate], not
                                      # sourced: cab floor ~1.45 m above ground on 650/65R38
                                      # rear tyres (axle centre ~0.85 m), seat index point
                                      # ~0.45 m above the floor -> ~1.90 m, h = 0.90 m
    topic: seat/accel_predicted       # the same Imu as the vertical: x beside z
    measured_topic: seat/accel
    field: linear_acceleration.x
  - name: floor                       # the cab floor under the seat (seat base), vertical:
    quantity: rigid_point_acceleration  # z2'' - x_seat th2'' at the seat's x (SEAT %: seat a_w
    axis: z                           # over floor a_w, ISO 10326-1)
    body: {heave: tractor.z2, pitch: tractor.th2}
    point: {x: -0.28, z: 0.45}        # m: x = x_seat; z, the floor's height above the CoG
                                      # (same estimate), does not enter a vertical output
    topic: floor/accel_predicted
    measured_topic: floor/accel
    field: linear_acceleration.z
