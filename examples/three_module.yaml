# Three modules of the two-module robot's kind in a row: nine rods, 27 sensors. Each
# module's rods run from its distal end to the base, so a rod of module k is 0.170 k - 0.010 m
# long at rest. SI units, angles in rad.
robot:
  name: three_module
  base:
    position: [0.0, 0.0, 0.0]
    orientation: [0.0, 0.0, 0.0, 1.0]   # quaternion x, y, z, w
  links:
    - name: module_1
      type: soft
      length: 0.160
      body:
        youngs_modulus: 1.10e+5           # silicone, Pa
        poisson_ratio: 0.5
        inner_radius: 0.0125
        outer_radius: 0.021
        density: 1070.0                   # kg/m^3; not in the paper, typical cured silicone
      rods:
        count: 3                          # evenly spaced, ending at this link's distal end
        offset_radius: 0.016
        angle_offset: 0.0                 # rod 1 on +y, then toward +z
        youngs_modulus: 1.0e+10           # NiTi, Pa
        poisson_ratio: 0.33
        radius: 0.00065
        density: 6450.0                   # kg/m^3; NiTi handbook value, not in the paper
        rest_length: 0.160
        actuated: true
      sensors:
        radius: 0.021                     # on the body surface, aligned with each rod
        spans: [[0.003, 0.053], [0.055, 0.105], [0.107, 0.157]]
      strains: {stretch: 0, bend_y: 3, bend_z: 3}
      discretization: {intervals: 4, zanna_order: 4}
    - name: connector
      type: rigid
      length: 0.010
      mass: 0.011                         # kg; estimate for a PLA disk of the body's section
    - name: module_2
      type: soft
      length: 0.160
      body:
        youngs_modulus: 1.10e+5
        poisson_ratio: 0.5
        inner_radius: 0.0125
        outer_radius: 0.021
        density: 1070.0
      rods:
        count: 3
        offset_radius: 0.016
        angle_offset: 1.0471975511965976  # 60 deg from module 1's set (an assumption)
        youngs_modulus: 1.0e+10
        poisson_ratio: 0.33
        radius: 0.00065
        density: 6450.0
        rest_length: 0.330
        actuated: true
      sensors:
        radius: 0.021
        spans: [[0.003, 0.053], [0.055, 0.105], [0.107, 0.157]]
      strains: {stretch: 0, bend_y: 3, bend_z: 3}
      discretization: {intervals: 4, zanna_order: 4}
    - name: connector_2
      type: rigid
      length: 0.010
      mass: 0.011                         # kg; estimate for a PLA disk of the body's section
    - name: module_3
      type: soft
      length: 0.160
      body:
        youngs_modulus: 1.10e+5
        poisson_ratio: 0.5
        inner_radius: 0.0125
        outer_radius: 0.021
        density: 1070.0
      rods:
        count: 3
        offset_radius: 0.016
        angle_offset: 2.0943951023931953  # 120 deg from module 1's set
        youngs_modulus: 1.0e+10
        poisson_ratio: 0.33
        radius: 0.00065
        density: 6450.0
        rest_length: 0.500
        actuated: true
      sensors:
        radius: 0.021
        spans: [[0.003, 0.053], [0.055, 0.105], [0.107, 0.157]]
      strains: {stretch: 0, bend_y: 3, bend_z: 3}
      discretization: {intervals: 4, zanna_order: 4}
scene:
  gravity: [0.0, 0.0, 0.0]                # m/s^2 in the base frame; zero = no gravity term
