# Shared data for the model configs (included by tractor.yaml, hence by every model).
# Not a model by itself. Sources: [S] standard or manufacturer document, [M] typical practice,
# [D] derived, as tagged in /work/shared/reference/hitch-and-implement-data.md ("data file").

materials:
  steel:                  # EN 1993-1-1 §3.2.6 structural steel [S] (data file)
    E: 210.0e+9           # Pa, Young's modulus
    G: 81.0e+9            # Pa, shear modulus (E / (2 (1 + 0.3)))
    rho: 7850.0           # kg/m^3

hitch_categories:         # ISO 730 hitch-point dimensions [S] (data file)
  cat2:
    ball_centres: 0.870   # m, lower-link ball centres, Cat 2 [S Deere operator manual]
    mast_height: 0.610    # m, upper to lower hitch points, Cat 2 [S ISO 730]
  cat3:
    ball_centres: 1.010   # m, lower-link ball centres, Cat 3 [S Deere operator manual]
    mast_height: 0.685    # m, upper to lower hitch points, Cat 3 [S ISO 730]
