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
                              # bolted/pinned steel structures 0.01-0.05]; see models.building_blocks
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
      anchor: [0.0, 0.30, 0.95]   # m, left cylinder anchor A4 on the linkage frame [own]; the
                              # anchor is above the lower link, so the cylinder pulls
      model: hydraulic        # hydraulic: locked oil columns (README "Lift hydraulics");
                              # steel: the paper's steel members (front_mounted_steel.yaml)
      section: {shape: tube, d: 0.080, t: 0.010}   # m, the cylinder as a steel tube (model:
                              # steel only) [own]
      hydraulic:              # one cylinder; sources: [H] HAWE fluid lexicon "hydraulic spring
                              # constant" (k = A^2 E_oil / V0), [O] industrialmonitordirect.com
                              # "Calculating hydraulic oil stiffness" (mineral oil 1.4-1.7 GPa;
                              # 1-2 % entrained air -> 0.7-1.0 GPa), [N] J. Vib. Meas. Diagn.
                              # (NUAA) 2017 abstract: hose volume-expansion modulus "selected
                              # between 70 and 350 MPa by experience"
        bore: 0.080           # m [own]: the issue's figure; two 80 mm cylinders pulling on the
                              # annulus lift 5.2 t at the hitch points at 190 bar in this pose [FE
                              # statics], the top of the 3.5-5 t of ~100 kW tractors' front
                              # linkages [own]
        rod: 0.045            # m [own]: the usual 80/45 bore/rod pair (ISO 3320 sizes)
        loaded_side: rod      # pulling cylinder: the weight loads the annulus (rod side)
        stroke: 0.250         # m [own]: ~0.6 m of hitch travel at half the lower link
        closed_length: 0.460  # m pin to pin, retracted [own]: stroke + 0.21 m for eyes, piston
                              # and gland. The geometry puts the pins 0.581 m apart (hitch points
                              # 0.45 m high, the pose we model as transport): 0.121 m out, rod
                              # chamber 0.129 m long (0.44 L)
        dead_volume: 1.7e-4   # m^3 [own]: 0.05 L of ports and fittings + half of 3 m of 10 mm
                              # steel pipe (0.12 L) from the valve, shared by the two cylinders
        hose: {length: 1.0, bore: 0.010, shared_by: 1}   # [own] 1 m DN10 branch hose per cylinder
                              # from the frame pipe (0.08 L)
        oil_bulk_modulus: 1.55e+9  # Pa [O, own]: 1.6 GPa, mid of mineral oil's 1.4-1.7 GPa [O]
                              # (1.4-1.8 GPa, data), less 3 % for 0.5 % free air (at 1 bar) at the
                              # 42 bar the weight holds (air 1.4 p: x/(1.4 p) = 2e-11 1/Pa)
        hose_wall_modulus: 3.0e+8  # Pa [N, own]: wire-braided (EN 853 2SN) hose, stiff end of
                              # 70-350 MPa [N]; with the oil in it 0.25 GPa
        loss_factor: 0.10     # [own]: hose-wall hysteresis and flow losses; a mode strained only
                              # in the cylinders gets zeta + 0.05 (vibtx_ros.dynamics.hydraulic)
        steel: {rod_length: 0.30, barrel_length: 0.40, barrel_wall: 0.0075}   # m [own]: rod and
                              # barrel in series with the oil (3 % of the compliance)
        mass_ends: [9.0, 5.0] # kg [own]: barrel with eyes at the anchor, rod and piston on the
                              # lower link (steel 7850 kg/m^3 of the sizes above)
    implement:
      name: front weight
      mass: 1000.0            # kg, 600-1500 kg (1000) [M data file]
      cog_ahead_of_hitch: 0.40   # m ahead of the front hitch points, 0.3-0.5 m [M]
      cog_height: 0.75        # m above ground: 0.6 m high block hung on the mast [own]
      inertia: [98.0, 51.0, 88.0]   # kg m^2 roll/pitch/yaw about Q: 0.9 x 0.5 x 0.6 m box [D]
    hold: [x, y, rx, rz]      # A DoFs held: the tractor model is planar
    labels:                   # what each parameter is, in words (reports)
      implement.mass: front weight mass
      lift_cylinder.hydraulic.oil_bulk_modulus: front lift oil stiffness (bulk modulus)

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
