# The MARS device as described in the paper: k_P = 600 °/s² (MARS trial keys say "600back").
name: mars
k_gravity_rad_s2: 10.4720      # 600 °/s²
k_spring_s2: 0.0
k_damping_s: 0.0
# The joystick gain of the MARS control box is not published unambiguously (Panic et al. 2015 quote
# "kJ = 12°/s at full deflection" with ±180 °/s² acceleration limits). PyVIP's gain is used so that
# models trained on MARS-format data act with the same authority in the VIP.
joystick_gain_rad_s2: 20.0
zero_input_drift_rad: 0.0
crash_angle_deg: 60.0
reset_min_rad: 0.125
reset_max_rad: 0.25
dt_s: 0.005                    # simulated at 200 Hz; MARS files are logged at 50 Hz
