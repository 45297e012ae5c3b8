# ROS parameters of the rdsr_model nodes (SI units). Empty paths use the bundled configs.
/**/model_node:
  ros__parameters:
    robot_description: ''
    rod_lengths_topic: rod_lengths
    tip_wrench_topic: tip_wrench
    base_frame: base_link
    tip_frame: rdsr_tip
    publish_tf: true               # /tf: the tip (tip_frame) and tf_prefix + each module's end
    tf_prefix: rdsr_
    gravity_enabled: true
    gravity: [9.81, 0.0, 0.0]      # the robot hangs along the base +x axis
    base_orientation: [0.0, 0.0, 0.0, 1.0]   # the robot's base in base_frame (x, y, z, w);
    # REP 103, z up: [0.0, 0.7071068, 0.0, 0.7071068] with gravity [0.0, 0.0, -9.81]
    rod_compliance: auto           # auto | on | off: the rods as axial springs (EA)
    tip_load_enabled: true
    max_tip_force: 100.0           # N; larger tip loads are rejected
    max_tip_moment: 10.0           # N m
    min_rod_length_ratio: 0.5      # accepted rod commands: [0.5, 2] x rest length
    max_rod_length_ratio: 2.0
    queue_depth: 100
    load_timeout: 0.5
    strains: auto                  # auto | paper | shear | medium | full | custom (orders below)
    strain_tolerance: 0.0005       # m; auto: largest estimated tip error against full
    strain_sensor_tolerance: 0.0001  # m; auto: and sensor-length error; 0: not used
    bending_order: 3
    stretch_order: 0
    torsion_order: -1
    shear_order: -1
    intervals: 4
    zanna_order: 4
    solver_tolerance: 1.0e-10
    max_iterations: 40
    max_material_strain: 0.5       # beyond: WARN, the linear material law is not credible
    max_rod_force: 30.0            # N; beyond: WARN (still published)
    solve_time_budget: 0.02        # s; a failing solve gives up after this
    warm_start: true
    backbone_samples: 34
    marker_period: 0.033
    diagnostics_period: 0.1
/**/sensor_node:
  ros__parameters:
    calibration: ''
    voltages_topic: daq/voltages
    queue_depth: 100
    pairing_tolerance: 0.05
    max_stamp_gap: 1.0             # s; farther stamps are warned about, not waited for
    max_pending: 1000
    min_length_ratio: 0.5          # plausible measured lengths: [0.5, 2] x rest length
    max_length_ratio: 2.0
    diagnostics_period: 0.1
/**/estimator_node:
  ros__parameters:
    robot_description: ''
    rod_lengths_topic: rod_lengths
    measured_topic: pss_lengths/measured
    rod_forces_topic: rod_forces/measured
    tare_topic: tip_wrench/tare     # std_msgs/Empty: the next measurement is the unloaded tare
    calibration: ''                 # PSS calibration YAML: starts from its tare, records new ones
    record_tare: true
    queue_depth: 100
    base_frame: base_link
    tip_frame: rdsr_tip
    publish_tf: true                # /tf: the sensed tip and module ends, tf_prefix + name
    tf_prefix: rdsr_sensed_
    estimate_frame: base            # base | tip: the axes of tip_wrench/estimated
    estimate: force                 # force | wrench (force and moment)
    strains: medium                 # paper | shear | medium | full
    gravity_enabled: true
    gravity: [9.81, 0.0, 0.0]
    base_orientation: [0.0, 0.0, 0.0, 1.0]
    rod_compliance: auto
    sensor_noise: 0.0001            # m, per sensor length
    rod_force_noise: 0.05           # N
    prior_std: 10.0                 # N (moments / body length)
    modulus_std: 0.2                # prior std of ln(modulus scale) per module; 0: exact
    self_calibration: false         # learn the modulus scales slowly, into the calibration file
    self_calibration_gain: 0.01     # share of the way to each good estimate's scales
    self_calibration_period: 10.0   # s between records of the learned scales
    weak_std: 0.5                   # N: a direction known worse than this is weakly observable
    min_length_ratio: 0.5           # plausible measured lengths: [0.5, 2] x rest length
    max_length_ratio: 2.0
    use_rod_forces: true
    rod_force_timeout: 0.5          # s
    max_rod_force: 30.0             # N, plausible |measured rod force|; a push within buckling
    solver_tolerance: 1.0e-10
    solve_time_budget: 0.05         # s per statics solve of the fit; 0: no limit
    estimate_time_budget: 0.2       # s per estimate, every solve included; 0: no limit
    backbone_samples: 34            # poses in backbone/estimated
    diagnostics_period: 0.1
/**/inverse_node:
  ros__parameters:
    robot_description: ''
    target_topic: tip_pose/target   # geometry_msgs/PoseStamped, in base_frame
    rod_lengths_topic: rod_lengths  # the current command: the answers stay close to it
    tip_wrench_topic: tip_wrench
    queue_depth: 10
    base_frame: base_link
    tip_frame: rdsr_tip
    use_orientation: false          # true: reach the target's orientation too
    orientation_mode: full          # full | direction (the tip's x axis alone)
    strains: medium                 # paper (fast, tens of mm off under load) | shear | medium | full
    gravity_enabled: true
    gravity: [9.81, 0.0, 0.0]
    base_orientation: [0.0, 0.0, 0.0, 1.0]
    rod_compliance: auto
    tip_load_enabled: true
    max_tip_force: 100.0            # N; larger tip loads are rejected
    max_tip_moment: 10.0            # N m
    load_timeout: 0.5               # s
    min_rod_length_ratio: 0.8       # answers command rods within [0.8, 1.2] x rest length
    max_rod_length_ratio: 1.2
    max_rod_force: 30.0             # N, |force| of every rod in an answer
    force_weight: 0.1               # objective: |dl / 1 mm|^2 + force_weight |u / 1 N|^2
    tip_tolerance: 1.0e-6           # m
    max_iterations: 200
    solver_tolerance: 1.0e-10
    diagnostics_period: 0.1
/**/sim_node:
  ros__parameters:
    robot_description: ''
    strains: full                  # the simulated robot's truth: full (all six strains)
    modulus_scale: 1.15            # its body's E over the description's: not the nodes' model
    density_scale: 1.05            # its body's density over the description's
    gravity_enabled: true
    gravity: [9.81, 0.0, 0.0]
    base_orientation: [0.0, 0.0, 0.0, 1.0]
    rod_lengths_topic: rod_lengths
    load_topic: sim/tip_wrench
    queue_depth: 10
    base_frame: base_link
    daq_rate: 1000.0               # Hz, daq/voltages
    truth_rate: 100.0              # Hz the statics are solved at; 0: each sample
    camera_rate: 30.0              # Hz, tip/ground_truth; 0: none
    camera_noise: 0.00015          # m per axis
    rod_force_rate: 0.0            # Hz, rod_forces/measured; 0: none
    rod_force_noise: 0.05
    rod_length_rate: 100.0         # Hz, rod_lengths/measured (the actuators); 0: none
    calibration: ''
    gain_spread: 0.0               # the sensors' gains about the calibration's; 0: exact
    offset_spread: 0.0
    voltage_noise: 0.002
    voltage_drift: 2.0e-05
    actuation_latency: 0.01        # s from a command to the actuators
    max_rod_speed: 0.05            # m/s
    load_source: topic             # topic (load_topic) | random_steps
    load_step_period: 5.0
    max_load: 2.94                 # N (300 gf)
    max_tip_force: 100.0
    max_tip_moment: 10.0
    seed: 0
    solver_tolerance: 1.0e-10
    diagnostics_period: 0.1
/**/controller_node:
  ros__parameters:
    robot_description: ''
    target_topic: tip_pose/target
    trajectory_topic: tip_pose/trajectory
    feedback_topic: tip_pose/estimated
    load_topic: tip_wrench/estimated
    modulus_topic: body_modulus/estimated
    measured_lengths_topic: rod_lengths/measured   # where the rods start
    queue_depth: 10
    rate: 100.0                    # Hz: a rod_lengths command each tick
    base_frame: base_link
    strains: medium                # the controller's inverse statics
    gravity_enabled: true
    gravity: [9.81, 0.0, 0.0]
    base_orientation: [0.0, 0.0, 0.0, 1.0]
    rod_compliance: auto
    use_load_feedback: true
    use_modulus_feedback: true     # solve with the estimated body moduli
    max_tip_force: 100.0
    max_tip_moment: 10.0
    min_rod_length_ratio: 0.8      # commands within [0.8, 1.2] x rest length
    max_rod_length_ratio: 1.2
    max_rod_force: 30.0
    force_weight: 0.1
    tip_tolerance: 1.0e-06
    max_iterations: 200
    solver_tolerance: 1.0e-10
    solve_budget: 0.004            # s of inverse solve a tick: past it, pause and hold
    correction_gain: 5.0           # 1/s, integral gain on the sensed tip's error
    load_gain: 5.0
    load_step: 0.5
    modulus_gain: 1.0              # 1/s: the model's moduli follow the estimates
    max_correction: 0.03           # m
    max_rod_speed: 0.02            # m/s per rod
    feedback_timeout: 0.1          # s without a sensed tip: hold the last command
    max_feedback_error: 0.15       # m from the model's tip: a sensed tip beyond is refused
    actuation_latency: 0.0
    retry_period: 0.2              # s before a failed or unreachable goal is solved again
    diagnostics_period: 0.1
