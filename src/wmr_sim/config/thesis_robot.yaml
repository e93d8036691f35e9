# The thesis robot (docs/thesis-notes.md, "Simulator"): the defaults of
# wmr_sim.params.THESIS_ROBOT, PHYSICS_STEP and CLOCK_PERIOD (test/test_sim_params.py checks it).
# Load on the motors and the robot alike:
#   --ros-args --params-file install/wmr_sim/share/wmr_sim/config/thesis_robot.yaml
# Each node reads the parameters it declares and ignores the rest.
/**:
  ros__parameters:
    wheel_separation: 0.5        # [m] L of eq. 3.3 (not in the thesis; calibrated by wmr_control)
    wheel_radius: 0.1            # [m] r (not in the thesis; calibrated by wmr_control)
    max_wheel_speed: 6.0         # [m/s] fig. 3.14
    max_voltage: .inf            # [V] driver voltage limit; .inf = none (see thesis-notes)
    motor_model: first_order     # first_order = eq. 3.28, second_order = eq. 3.25
    motor_gain: 0.05             # [rad/s per V] K_m, eq. 3.28
    motor_time_constant: 0.00125 # [s] tau, eq. 3.28
    armature_resistance: 11.2    # [ohm] R_a, thesis line 459 (eq. 3.25)
    armature_inductance: 0.1215  # [H] L_a
    rotor_inertia: 0.02215       # [kg m^2] J
    viscous_friction: 0.002953   # [N m s/rad] c
    torque_constant: 1.28        # [N m/A] K_ma
    back_emf_constant: 1.28      # [V s/rad] K_b
    physics_step: 0.001          # [s] motor integration step
    clock_period: 0.01           # [s] sim-time tick of /clock
