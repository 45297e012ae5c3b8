# One-module rig of Wang et al. (Table I): the three rods are free (stiffness only, no force).
# The rig is a horizontal cantilever along +x with gravity along -z. SI units, angles in rad.
robot:
  name: rdsr_one_module
  base:
    position: [0.0, 0.0, 0.0]
    orientation: [0.0, 0.0, 0.0, 1.0]
  links:
    - name: module_1
      type: soft
      length: 0.160
      body:
        youngs_modulus: 1.10e+5
        poisson_ratio: 0.5
        inner_radius: 0.0125
        outer_radius: 0.021
        density: 1070.0                   # kg/m^3; not in the paper
      rods:
        count: 3
        offset_radius: 0.016
        angle_offset: 0.0
        youngs_modulus: 1.0e+10
        poisson_ratio: 0.33
        radius: 0.00065
        density: 6450.0
        rest_length: 0.160
        actuated: false
      sensors:
        radius: 0.021
        spans: [[0.003, 0.053], [0.055, 0.105], [0.107, 0.157]]
      strains: {stretch: 0, bend_y: 3, bend_z: 3}
      discretization: {intervals: 4, zanna_order: 4}
scene:
  gravity: [0.0, 0.0, -9.81]
