# REF's PyVIP constants (HITL-VIP, python_vip/Pendulum.py), in physics (simulated) time.
name: pyvip
k_gravity_rad_s2: 7.35075      # 3g/(4L), g = 9.801 m/s², L = 1 m, I = mL²/3  (≈ 421 °/s²)
k_spring_s2: 0.0               # ksp / (4/3·mL²); 0 in every shipped protocol
k_damping_s: 0.0               # bv / (4/3·mL²); 0 in every shipped protocol
joystick_gain_rad_s2: 20.0     # REF: ω += 0.1·d rad/s per 5-ms step
zero_input_drift_rad: 0.0      # REF: 0.01 (θ pushed away from upright on every step with d == 0 exactly)
crash_angle_deg: 60.0
reset_min_rad: 0.125           # |θ₀| ∈ [ipoff/2, ipoff] rad with ipoff = 0.25 → [7.16°, 14.32°], ω₀ = 0
reset_max_rad: 0.25
dt_s: 0.005                    # 200 Hz; a 30-s trial is 6000 steps
