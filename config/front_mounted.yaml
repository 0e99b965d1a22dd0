# Tractor + front three-point linkage + rigid front-mounted machine (paper §3.3, Fig. 3,
# coupled as in §4.3). Sources: [P] paper, [S]/[M]/[D] as tagged in hitch-and-implement-data.md
# ("data file"), [own] our choice where no source gives a number.
# Linkage local frame: x forward, y left, z up, origin on the ground under the coupling
# node A (x_A = +1.93 m from the frame CoG, at the CoG height of tractor.yaml).
include: tractor.yaml
name: front_mounted
description: Tractor with a 1000 kg front weight on the front three-point linkage (Cat 2)

substructures:
  front_machine:
    type: front_linkage
    category: cat2            # front linkages reuse the ISO 730 category dimensions at the hitch
                              # points [M data file]; Cat 2 for this class of front hitch [own]
    material: steel
    joints: pinned            # balls and pins; lower links on a cross-shaft (pin about y)
    max_element_length: 0.25  # m: 2-3 elements per member
    damping: {model: modal, zeta: 0.02}   # ratio of every mode on a rigid support [M own:
                              # bolted/pinned steel structures 0.01-0.05]; see models.common
    lower_link:
      pivot: [0.0, 0.225, 0.50]   # m, left pivot A2: x = 0, i.e. a = 0.25 m ahead of the front
                              # axle [P]; y = 450/2 mm (Cat 2 pivot spacing 390-505 mm [S]);
                              # z = 0.50 m [own]
      length: 0.70            # m, front lower links 0.5-0.7 m [M]; puts the hitch points 0.92 m
                              # ahead of the front axle (0.9-1.2 m [M])
      hitch_height: 0.45      # m, hitch points at working height [own, as rear]
      section: {shape: rectangle, b: 0.030, h: 0.080}   # m, Cat 2 forged flat 25-30 x 70-90 mm [M]
    top_link:
      pivot_height: 1.00      # m, top-link pin on the front linkage frame [own]
      length: 0.50            # m, shorter than a rear top link (no data) [own]
      section: {shape: tube, d: 0.055, t: 0.007}   # m, Cat 2 tube 50-60 x 6-8 mm [M]
    lift_cylinder:
      at: 0.50                # fraction of the lower link from its pivot [own]
      anchor: [0.0, 0.30, 0.95]   # m, left cylinder anchor A4 on the linkage frame [own]
      section: {shape: tube, d: 0.080, t: 0.010}   # m, cylinder barrel as a steel tube [own];
                              # oil-column compliance not modelled (models.front_linkage)
    implement:
      name: front weight
      mass: 1000.0            # kg, 600-1500 kg (1000) [M data file]
      cog_ahead_of_hitch: 0.40   # m ahead of the front hitch points, 0.3-0.5 m [M]
      cog_height: 0.75        # m above ground: 0.6 m high block hung on the mast [own]
      inertia: [98.0, 51.0, 88.0]   # kg m^2 roll/pitch/yaw about Q: 0.9 x 0.5 x 0.6 m box [D]
    hold: [x, y, rx, rz]      # A DoFs held: the tractor model is planar

couplings:
  - [front_machine.A.z, tractor.A.z]
  - [front_machine.A.ry, tractor.A.ry]

inputs:
  - name: hitch
    topic: hitch/wrench
    msg_type: geometry_msgs/msg/WrenchStamped
    quantity: force           # N, N m at the machine CoG Q
    channels: [{field: wrench.force.z, dof: front_machine.Q.z},
               {field: wrench.force.x, dof: front_machine.Q.x},
               {field: wrench.torque.y, dof: front_machine.Q.ry}]
