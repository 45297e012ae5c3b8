# One 200 mm module driven by four rods at 90 degrees. Opposite rods bend the module the same
# way, so their lengths are dependent (l1 + l3 = l2 + l4 for every shape): inextensible rods
# would leave a share of their forces undetermined, and the rods are solved as axial springs
# (EA from their modulus and radius). SI units, angles in rad.
robot:
  name: four_rod_module
  base:
    position: [0.0, 0.0, 0.0]
    orientation: [0.0, 0.0, 0.0, 1.0]
  links:
    - name: module_1
      type: soft
      length: 0.200
      body:
        youngs_modulus: 1.10e+5
        poisson_ratio: 0.5
        inner_radius: 0.0125
        outer_radius: 0.021
        density: 1070.0
      rods:
        count: 4                          # rod 1 on +y, then every 90 degrees toward +z
        offset_radius: 0.016
        angle_offset: 0.0
        youngs_modulus: 1.0e+10           # NiTi, Pa: EA = 13.3 kN at this radius
        poisson_ratio: 0.33
        radius: 0.00065
        density: 6450.0
        rest_length: 0.200
        actuated: true
      sensors:
        radius: 0.021
        spans: [[0.003, 0.063], [0.070, 0.130], [0.137, 0.197]]
      strains: {stretch: 0, bend_y: 3, bend_z: 3}
      discretization: {intervals: 4, zanna_order: 4}
scene:
  gravity: [0.0, 0.0, 0.0]
