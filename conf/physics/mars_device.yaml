# The MARS with its control box's kinematic limits (Panic et al. 2015: |φ̈| ≤ 180 °/s², |φ̇| ≤ 300 °/s).
# The `mars` preset has no limits; with them a fall builds up over a second or more, so crashes
# become visible 800 ms ahead. The synthetic MARS-format file is flown on this preset
# (conf/generate.yaml; physics@mars_physics=mars for the unlimited device). In the VIP:
#   python -m vip.run physics=mars_device pilot=human_good
name: mars_device
k_gravity_rad_s2: 10.4720      # 600 °/s²
k_spring_s2: 0.0
k_damping_s: 0.0
joystick_gain_rad_s2: 20.0     # as in `mars` (PyVIP's gain)
zero_input_drift_rad: 0.0
crash_angle_deg: 60.0
accel_limit_rad_s2: 3.14159    # 180 °/s²
velocity_limit_rad_s: 5.23599  # 300 °/s
reset_min_rad: 0.125
reset_max_rad: 0.25
dt_s: 0.005
