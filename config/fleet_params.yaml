# Every setting of the fleet's nodes at its default, for
#   ros2 run thruster_sim fleet --ros-args --params-file \
#     $(ros2 pkg prefix thruster_sim)/share/thruster_sim/config/fleet_params.yaml
# (the SMD Quantum layout; generated from thruster_sim/settings.py by
#  python -m thruster_sim.settings params-file).
# Edit what you need and delete the rest. Integers are accepted for decimal values.

/**:
  ros__parameters:
    # true: the node clock follows /clock (set it on every node of the fleet).
    use_sim_time: false

thruster_supervisor:
  ros__parameters:
    # Rate of the hydraulic model; a whole multiple of publish_rate_hz. (10 – 20000 Hz; read-only)
    physics_rate_hz: 1000.0
    # Rate of thrust_wrench, joint_state, hydraulics and body_wrench. (1 – 1000 Hz; read-only)
    publish_rate_hz: 100.0
    # Vehicle layout: a name in the package's config/ (quantum: the SMD Quantum) or a YAML path. fleet runs a node per thruster, 100 at most. (read-only)
    layout: "quantum"
    # Also run the thrust allocator (cmd_wrench in, cmd_thrust out). (read-only)
    allocator: false
    # Record every fleet topic to a rosbag2 MCAP bag. (read-only)
    record: true
    # Directory the bag directory fleet_<date-time> is created in. (read-only)
    record_directory: "bags"
    # Topics (names or fnmatch patterns) to record; empty: all of the fleet's. (read-only)
    record_topics: []
    # MCAP chunk compression; none: about 3x larger. (none, zstd; read-only)
    record_compression: "zstd"
    # Close an MCAP chunk at least this often: the most that SIGKILL can lose. (0.05 – 60 s; read-only)
    record_flush_interval_s: 1.0
    # Rate of thrusters/markers (physics time); 0: no markers topic. (0 – 100 Hz; read-only)
    markers_rate_hz: 20.0
    # Arrow length in thrusters/markers per kN of thrust or body force. (0.001 – 10 m/kN)
    markers_scale_m_per_kN: 0.1
    # Publish the robot model: robot_description (the URDF), the thruster mounts on /tf_static and the propeller joints on /tf; false when robot_state_publisher publishes them from the URDF and the joint_state topics (docs/ROBOT_MODEL.md). odom -> base_link comes from the fleet either way. (read-only)
    publish_robot_model: true
    # Rate of the propeller joints' TF on /tf (physics time, at most the publish rate). (0.1 – 1000 Hz; read-only)
    joint_tf_rate_hz: 20.0
    # Rate of each thruster's thrust_wrench, joint_state and hydraulics (physics time), a whole divisor of publish_rate_hz; 0: the publish rate. body_wrench stays at the publish rate. (0 – 1000 Hz; read-only)
    thruster_telemetry_rate_hz: 0.0
    # The fleet owns time: it publishes /clock and steps at real_time_factor; its nodes follow it (leave use_sim_time false on them). (read-only)
    clock: false
    # With clock: simulated seconds per wall second (1 real time, k k times faster); 0: as fast as the CPU allows. (0 – 1000; read-only)
    real_time_factor: 1.0
    # With clock and allocator: hold each period until the controller answers it on cmd_wrench_stamped (stamped with that time), or with an unstamped command (cmd_wrench, a JointState on cmd_thrust, a Float64 on a thruster's cmd_thrust or cmd_voltage), which answers the period pending when it arrives; at most lockstep_timeout_s; /clock starts once a controller is there. (read-only)
    lockstep: true
    # Wall time the lock-step waits for the controller's answer before stepping without it. (0.001 – 60 s; read-only)
    lockstep_timeout_s: 0.5
    # Simulate the vehicle the thrusters push (Fossen 6-DOF): odom, accel, odom -> base_link on /tf and the reset_vehicle service; false: the open-ended fleet (your simulator moves the vehicle), propellers at zero advance speed. (read-only)
    vehicle: true
    # Vehicle parameter set: a name in config/vehicles or a YAML path (SNAME coefficients). A layout of your own moves the Quantum's hull unless this names its vehicle's file (or vehicle:=false). (read-only)
    vehicle_type: "quantum"
    # With the vehicle: four_quadrant (K_T, K_Q with the advance ratio J and the quadrant, Ka 4-70 in nozzle 19A) or paper (eqs. 6-7, J = 0). (four_quadrant, paper; read-only)
    propeller_model: "four_quadrant"
    # The vehicle's RK4 step: a whole multiple of the physics step and a whole divisor of the publish period; the advance speed is held and the thrusters' wrench averaged over it (docs/VEHICLE.md). (5e-05 – 0.01 s; read-only)
    vehicle_step_s: 0.01
    # Initial x of base_link in odom (ENU: x east, y north, z up); also where reset_vehicle puts it. (-100000 – 100000 m; read-only)
    initial_x_m: 0.0
    # Initial y of base_link in odom (ENU: x east, y north, z up); also where reset_vehicle puts it. (-100000 – 100000 m; read-only)
    initial_y_m: 0.0
    # Initial z of base_link in odom (ENU: x east, y north, z up); also where reset_vehicle puts it. (-100000 – 100000 m; read-only)
    initial_z_m: 0.0
    # Initial roll of base_link in odom (REP-103: Z-Y-X, yaw about z up from east). (-3.14159 – 3.14159 rad; read-only)
    initial_roll_rad: 0.0
    # Initial pitch of base_link in odom (REP-103: Z-Y-X, yaw about z up from east). (-3.14159 – 3.14159 rad; read-only)
    initial_pitch_rad: 0.0
    # Initial yaw of base_link in odom (REP-103: Z-Y-X, yaw about z up from east). (-3.14159 – 3.14159 rad; read-only)
    initial_yaw_rad: 0.0
    # Feed the thrusters from the layout's hydraulic power unit (pump, supply line, relief: docs/HPU.md); false, or a layout without hpu:, gives every valve the paper's constant supply. (read-only)
    hpu: true
    # YAML file of time-tagged faults (docs/HPU.md), applied from the fleet's start (supervisor: from when it reaches every thruster the file names; a thruster's entries go to the node thruster_<name>); empty: none. (read-only)
    fault_scenario: ""
    # Flow the other consumers (manipulators, tools) take at rated pressure, an orifice (needs hpu:=true). (0 – 10000 L/min)
    hpu_other_demand_L_per_min: 0.0
    # Fault: this share of the pump's flow limit is lost (needs hpu:=true). (0 – 100 %)
    hpu_pump_flow_loss_pct: 0.0
    # The pump compensator's working-pressure set point; another value is a fault (needs hpu:=true). (1e+06 – 1e+08 Pa)
    hpu_pressure_setpoint_Pa: 32000000.0
    # Fault: the pump delivers nothing (its flow decays with the compensator lag; needs hpu:=true).
    hpu_total_loss: false
    # Fault: a leak from the supply line to the return, this flow at rated pressure, an orifice (needs hpu:=true). (0 – 10000 L/min)
    hpu_line_leak_L_per_min: 0.0

thrust_allocator:
  ros__parameters:
    # Allocation rate; the rate limits use it. (1 – 1000 Hz; read-only)
    rate_hz: 100.0
    # With no request for this long, allocate zero. (0.01 – 60 s)
    wrench_timeout_s: 0.5
    # Thrusters to leave out (failed); the others take over. At least one must stay enabled.
    disabled_thrusters: []
    # Keep the thrusts within the flow the HPU has for the thrusters (hpu/state, else available_flow_m3_s): the request is scaled down along its direction.
    flow_budget: true
    # The flow for the thrusters while no hpu/state arrives (1 m^3/s = 60 000 L/min). (0 – 1 m^3/s)
    available_flow_m3_s: 0.0035

# hfl: HTE380BA-32
thruster_hfl:
  ros__parameters:
    # Name of the thruster: its topics are thrusters/<name>/... (read-only)
    thruster_name: "hfl"
    # Frame of thrust_wrench; thrust acts along its +x axis. (read-only)
    frame_id: "hfl"
    # Name of this thruster in JointState commands and output. (read-only)
    joint_name: "hfl_joint"
    # Watchdog: with no command for this long the desired thrust ramps to zero. (0.01 – 60 s)
    cmd_timeout_s: 0.5
    # Saturation of the desired thrust, eq. (12); applies at once, also to a held command. (1 N – the thruster type's eq. (12) limit)
    max_thrust_N: 6000.0
    # Rate limit of the desired thrust, eq. (15). (1 – 1e+07 N/s)
    max_thrust_rate_N_per_s: 40000.0
    # u_v = f(T): refit (the exact inverse of this model's steady thrust) or paper (eq. 16, HTE380BA-32 only). (refit, paper)
    control_curve: "refit"
    # false: the valve is closed and the thruster gives no thrust (fault injection).
    enabled: true
    # Fault: this share of the servo-valve gain K_sv (eq. 1) is lost (needs the HPU model, hpu:=true). (0 – 100 %)
    fault_valve_gain_loss_pct: 0.0
    # Fault: the spool stays at fault_spool_position_mm whatever the command (needs hpu:=true).
    fault_spool_stuck: false
    # Where a stuck spool stays (eq. 1 opening), within the type's spool travel. (-5 – 5 mm)
    fault_spool_position_mm: 0.0
    # Fault: internal leakage K_c + C_ic (eqs. 2-3) times this; 1: healthy, no less (needs hpu:=true). (1 – 1000)
    fault_leakage_factor: 1.0
    # Fault: this share of the motor torque D_M p_L (eq. 5) is lost (needs hpu:=true). (0 – 100 %)
    fault_motor_efficiency_loss_pct: 0.0
    # Fault: this share of the thrust (eq. 7) is lost at the same torque, a fouled propeller (needs hpu:=true). (0 – 100 %)
    fault_propeller_efficiency_loss_pct: 0.0

# hfr: HTE380BA-32
thruster_hfr:
  ros__parameters:
    # Name of the thruster: its topics are thrusters/<name>/... (read-only)
    thruster_name: "hfr"
    # Frame of thrust_wrench; thrust acts along its +x axis. (read-only)
    frame_id: "hfr"
    # Name of this thruster in JointState commands and output. (read-only)
    joint_name: "hfr_joint"
    # Watchdog: with no command for this long the desired thrust ramps to zero. (0.01 – 60 s)
    cmd_timeout_s: 0.5
    # Saturation of the desired thrust, eq. (12); applies at once, also to a held command. (1 N – the thruster type's eq. (12) limit)
    max_thrust_N: 6000.0
    # Rate limit of the desired thrust, eq. (15). (1 – 1e+07 N/s)
    max_thrust_rate_N_per_s: 40000.0
    # u_v = f(T): refit (the exact inverse of this model's steady thrust) or paper (eq. 16, HTE380BA-32 only). (refit, paper)
    control_curve: "refit"
    # false: the valve is closed and the thruster gives no thrust (fault injection).
    enabled: true
    # Fault: this share of the servo-valve gain K_sv (eq. 1) is lost (needs the HPU model, hpu:=true). (0 – 100 %)
    fault_valve_gain_loss_pct: 0.0
    # Fault: the spool stays at fault_spool_position_mm whatever the command (needs hpu:=true).
    fault_spool_stuck: false
    # Where a stuck spool stays (eq. 1 opening), within the type's spool travel. (-5 – 5 mm)
    fault_spool_position_mm: 0.0
    # Fault: internal leakage K_c + C_ic (eqs. 2-3) times this; 1: healthy, no less (needs hpu:=true). (1 – 1000)
    fault_leakage_factor: 1.0
    # Fault: this share of the motor torque D_M p_L (eq. 5) is lost (needs hpu:=true). (0 – 100 %)
    fault_motor_efficiency_loss_pct: 0.0
    # Fault: this share of the thrust (eq. 7) is lost at the same torque, a fouled propeller (needs hpu:=true). (0 – 100 %)
    fault_propeller_efficiency_loss_pct: 0.0

# hrl: HTE380BA-32
thruster_hrl:
  ros__parameters:
    # Name of the thruster: its topics are thrusters/<name>/... (read-only)
    thruster_name: "hrl"
    # Frame of thrust_wrench; thrust acts along its +x axis. (read-only)
    frame_id: "hrl"
    # Name of this thruster in JointState commands and output. (read-only)
    joint_name: "hrl_joint"
    # Watchdog: with no command for this long the desired thrust ramps to zero. (0.01 – 60 s)
    cmd_timeout_s: 0.5
    # Saturation of the desired thrust, eq. (12); applies at once, also to a held command. (1 N – the thruster type's eq. (12) limit)
    max_thrust_N: 6000.0
    # Rate limit of the desired thrust, eq. (15). (1 – 1e+07 N/s)
    max_thrust_rate_N_per_s: 40000.0
    # u_v = f(T): refit (the exact inverse of this model's steady thrust) or paper (eq. 16, HTE380BA-32 only). (refit, paper)
    control_curve: "refit"
    # false: the valve is closed and the thruster gives no thrust (fault injection).
    enabled: true
    # Fault: this share of the servo-valve gain K_sv (eq. 1) is lost (needs the HPU model, hpu:=true). (0 – 100 %)
    fault_valve_gain_loss_pct: 0.0
    # Fault: the spool stays at fault_spool_position_mm whatever the command (needs hpu:=true).
    fault_spool_stuck: false
    # Where a stuck spool stays (eq. 1 opening), within the type's spool travel. (-5 – 5 mm)
    fault_spool_position_mm: 0.0
    # Fault: internal leakage K_c + C_ic (eqs. 2-3) times this; 1: healthy, no less (needs hpu:=true). (1 – 1000)
    fault_leakage_factor: 1.0
    # Fault: this share of the motor torque D_M p_L (eq. 5) is lost (needs hpu:=true). (0 – 100 %)
    fault_motor_efficiency_loss_pct: 0.0
    # Fault: this share of the thrust (eq. 7) is lost at the same torque, a fouled propeller (needs hpu:=true). (0 – 100 %)
    fault_propeller_efficiency_loss_pct: 0.0

# hrr: HTE380BA-32
thruster_hrr:
  ros__parameters:
    # Name of the thruster: its topics are thrusters/<name>/... (read-only)
    thruster_name: "hrr"
    # Frame of thrust_wrench; thrust acts along its +x axis. (read-only)
    frame_id: "hrr"
    # Name of this thruster in JointState commands and output. (read-only)
    joint_name: "hrr_joint"
    # Watchdog: with no command for this long the desired thrust ramps to zero. (0.01 – 60 s)
    cmd_timeout_s: 0.5
    # Saturation of the desired thrust, eq. (12); applies at once, also to a held command. (1 N – the thruster type's eq. (12) limit)
    max_thrust_N: 6000.0
    # Rate limit of the desired thrust, eq. (15). (1 – 1e+07 N/s)
    max_thrust_rate_N_per_s: 40000.0
    # u_v = f(T): refit (the exact inverse of this model's steady thrust) or paper (eq. 16, HTE380BA-32 only). (refit, paper)
    control_curve: "refit"
    # false: the valve is closed and the thruster gives no thrust (fault injection).
    enabled: true
    # Fault: this share of the servo-valve gain K_sv (eq. 1) is lost (needs the HPU model, hpu:=true). (0 – 100 %)
    fault_valve_gain_loss_pct: 0.0
    # Fault: the spool stays at fault_spool_position_mm whatever the command (needs hpu:=true).
    fault_spool_stuck: false
    # Where a stuck spool stays (eq. 1 opening), within the type's spool travel. (-5 – 5 mm)
    fault_spool_position_mm: 0.0
    # Fault: internal leakage K_c + C_ic (eqs. 2-3) times this; 1: healthy, no less (needs hpu:=true). (1 – 1000)
    fault_leakage_factor: 1.0
    # Fault: this share of the motor torque D_M p_L (eq. 5) is lost (needs hpu:=true). (0 – 100 %)
    fault_motor_efficiency_loss_pct: 0.0
    # Fault: this share of the thrust (eq. 7) is lost at the same torque, a fouled propeller (needs hpu:=true). (0 – 100 %)
    fault_propeller_efficiency_loss_pct: 0.0

# vfl: HTE300BA-23
thruster_vfl:
  ros__parameters:
    # Name of the thruster: its topics are thrusters/<name>/... (read-only)
    thruster_name: "vfl"
    # Frame of thrust_wrench; thrust acts along its +x axis. (read-only)
    frame_id: "vfl"
    # Name of this thruster in JointState commands and output. (read-only)
    joint_name: "vfl_joint"
    # Watchdog: with no command for this long the desired thrust ramps to zero. (0.01 – 60 s)
    cmd_timeout_s: 0.5
    # Saturation of the desired thrust, eq. (12); applies at once, also to a held command. (1 N – the thruster type's eq. (12) limit)
    max_thrust_N: 4750.0
    # Rate limit of the desired thrust, eq. (15). (1 – 1e+07 N/s)
    max_thrust_rate_N_per_s: 50000.0
    # u_v = f(T): refit (the exact inverse of this model's steady thrust) or paper (eq. 16, HTE380BA-32 only). (refit, paper)
    control_curve: "refit"
    # false: the valve is closed and the thruster gives no thrust (fault injection).
    enabled: true
    # Fault: this share of the servo-valve gain K_sv (eq. 1) is lost (needs the HPU model, hpu:=true). (0 – 100 %)
    fault_valve_gain_loss_pct: 0.0
    # Fault: the spool stays at fault_spool_position_mm whatever the command (needs hpu:=true).
    fault_spool_stuck: false
    # Where a stuck spool stays (eq. 1 opening), within the type's spool travel. (-5 – 5 mm)
    fault_spool_position_mm: 0.0
    # Fault: internal leakage K_c + C_ic (eqs. 2-3) times this; 1: healthy, no less (needs hpu:=true). (1 – 1000)
    fault_leakage_factor: 1.0
    # Fault: this share of the motor torque D_M p_L (eq. 5) is lost (needs hpu:=true). (0 – 100 %)
    fault_motor_efficiency_loss_pct: 0.0
    # Fault: this share of the thrust (eq. 7) is lost at the same torque, a fouled propeller (needs hpu:=true). (0 – 100 %)
    fault_propeller_efficiency_loss_pct: 0.0

# vfr: HTE300BA-23
thruster_vfr:
  ros__parameters:
    # Name of the thruster: its topics are thrusters/<name>/... (read-only)
    thruster_name: "vfr"
    # Frame of thrust_wrench; thrust acts along its +x axis. (read-only)
    frame_id: "vfr"
    # Name of this thruster in JointState commands and output. (read-only)
    joint_name: "vfr_joint"
    # Watchdog: with no command for this long the desired thrust ramps to zero. (0.01 – 60 s)
    cmd_timeout_s: 0.5
    # Saturation of the desired thrust, eq. (12); applies at once, also to a held command. (1 N – the thruster type's eq. (12) limit)
    max_thrust_N: 4750.0
    # Rate limit of the desired thrust, eq. (15). (1 – 1e+07 N/s)
    max_thrust_rate_N_per_s: 50000.0
    # u_v = f(T): refit (the exact inverse of this model's steady thrust) or paper (eq. 16, HTE380BA-32 only). (refit, paper)
    control_curve: "refit"
    # false: the valve is closed and the thruster gives no thrust (fault injection).
    enabled: true
    # Fault: this share of the servo-valve gain K_sv (eq. 1) is lost (needs the HPU model, hpu:=true). (0 – 100 %)
    fault_valve_gain_loss_pct: 0.0
    # Fault: the spool stays at fault_spool_position_mm whatever the command (needs hpu:=true).
    fault_spool_stuck: false
    # Where a stuck spool stays (eq. 1 opening), within the type's spool travel. (-5 – 5 mm)
    fault_spool_position_mm: 0.0
    # Fault: internal leakage K_c + C_ic (eqs. 2-3) times this; 1: healthy, no less (needs hpu:=true). (1 – 1000)
    fault_leakage_factor: 1.0
    # Fault: this share of the motor torque D_M p_L (eq. 5) is lost (needs hpu:=true). (0 – 100 %)
    fault_motor_efficiency_loss_pct: 0.0
    # Fault: this share of the thrust (eq. 7) is lost at the same torque, a fouled propeller (needs hpu:=true). (0 – 100 %)
    fault_propeller_efficiency_loss_pct: 0.0

# vrl: HTE300BA-23
thruster_vrl:
  ros__parameters:
    # Name of the thruster: its topics are thrusters/<name>/... (read-only)
    thruster_name: "vrl"
    # Frame of thrust_wrench; thrust acts along its +x axis. (read-only)
    frame_id: "vrl"
    # Name of this thruster in JointState commands and output. (read-only)
    joint_name: "vrl_joint"
    # Watchdog: with no command for this long the desired thrust ramps to zero. (0.01 – 60 s)
    cmd_timeout_s: 0.5
    # Saturation of the desired thrust, eq. (12); applies at once, also to a held command. (1 N – the thruster type's eq. (12) limit)
    max_thrust_N: 4750.0
    # Rate limit of the desired thrust, eq. (15). (1 – 1e+07 N/s)
    max_thrust_rate_N_per_s: 50000.0
    # u_v = f(T): refit (the exact inverse of this model's steady thrust) or paper (eq. 16, HTE380BA-32 only). (refit, paper)
    control_curve: "refit"
    # false: the valve is closed and the thruster gives no thrust (fault injection).
    enabled: true
    # Fault: this share of the servo-valve gain K_sv (eq. 1) is lost (needs the HPU model, hpu:=true). (0 – 100 %)
    fault_valve_gain_loss_pct: 0.0
    # Fault: the spool stays at fault_spool_position_mm whatever the command (needs hpu:=true).
    fault_spool_stuck: false
    # Where a stuck spool stays (eq. 1 opening), within the type's spool travel. (-5 – 5 mm)
    fault_spool_position_mm: 0.0
    # Fault: internal leakage K_c + C_ic (eqs. 2-3) times this; 1: healthy, no less (needs hpu:=true). (1 – 1000)
    fault_leakage_factor: 1.0
    # Fault: this share of the motor torque D_M p_L (eq. 5) is lost (needs hpu:=true). (0 – 100 %)
    fault_motor_efficiency_loss_pct: 0.0
    # Fault: this share of the thrust (eq. 7) is lost at the same torque, a fouled propeller (needs hpu:=true). (0 – 100 %)
    fault_propeller_efficiency_loss_pct: 0.0

# vrr: HTE300BA-23
thruster_vrr:
  ros__parameters:
    # Name of the thruster: its topics are thrusters/<name>/... (read-only)
    thruster_name: "vrr"
    # Frame of thrust_wrench; thrust acts along its +x axis. (read-only)
    frame_id: "vrr"
    # Name of this thruster in JointState commands and output. (read-only)
    joint_name: "vrr_joint"
    # Watchdog: with no command for this long the desired thrust ramps to zero. (0.01 – 60 s)
    cmd_timeout_s: 0.5
    # Saturation of the desired thrust, eq. (12); applies at once, also to a held command. (1 N – the thruster type's eq. (12) limit)
    max_thrust_N: 4750.0
    # Rate limit of the desired thrust, eq. (15). (1 – 1e+07 N/s)
    max_thrust_rate_N_per_s: 50000.0
    # u_v = f(T): refit (the exact inverse of this model's steady thrust) or paper (eq. 16, HTE380BA-32 only). (refit, paper)
    control_curve: "refit"
    # false: the valve is closed and the thruster gives no thrust (fault injection).
    enabled: true
    # Fault: this share of the servo-valve gain K_sv (eq. 1) is lost (needs the HPU model, hpu:=true). (0 – 100 %)
    fault_valve_gain_loss_pct: 0.0
    # Fault: the spool stays at fault_spool_position_mm whatever the command (needs hpu:=true).
    fault_spool_stuck: false
    # Where a stuck spool stays (eq. 1 opening), within the type's spool travel. (-5 – 5 mm)
    fault_spool_position_mm: 0.0
    # Fault: internal leakage K_c + C_ic (eqs. 2-3) times this; 1: healthy, no less (needs hpu:=true). (1 – 1000)
    fault_leakage_factor: 1.0
    # Fault: this share of the motor torque D_M p_L (eq. 5) is lost (needs hpu:=true). (0 – 100 %)
    fault_motor_efficiency_loss_pct: 0.0
    # Fault: this share of the thrust (eq. 7) is lost at the same torque, a fouled propeller (needs hpu:=true). (0 – 100 %)
    fault_propeller_efficiency_loss_pct: 0.0
