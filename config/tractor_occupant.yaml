# The tractor of tractor.yaml with a seated occupant on the seat pan instead of the paper's
# rigid 88 kg m1. Source of the body: Fairley & Griffin (1989), "The apparent mass of the
# seated human body: vertical vibration", J. Biomech. 22(2): 81-94, their single-DoF model
# (a mass on the seat through a spring and a damper; the part of the body that moves with
# the seat stays rigid on it): 45.6 kg sprung, 44 130 N/m, 1 485 N s/m (4.95 Hz, zeta 0.52).
# m1 = 88 - 45.6 = 42.4 kg keeps the seat + operator mass of the paper [P §4]. The seat IMU
# reads the seat pan (tractor.z1), as real seat sensors do. Update candidates: occupant_mass,
# occupant_k, occupant_c (vibtx update --config tractor_occupant).
include: tractor.yaml
name: tractor_occupant
description: Lumped 4-DoF tractor (paper 3.1) with a seated occupant (Fairley & Griffin 1989)

substructures:
  tractor:
    m1: 42.4              # kg, seat pan + the rigid part of the occupant
    occupant_mass: 45.6   # kg, sprung body mass [Fairley & Griffin 1989]
    occupant_k: 44130.0   # N/m [Fairley & Griffin 1989]
    occupant_c: 1485.0    # N s/m [Fairley & Griffin 1989]
