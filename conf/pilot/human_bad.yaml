# A synthetic disoriented human (vip.data.synthetic.SyntheticHuman): person `person` of the
# Bad group of population `seed`, i.e. the same person as in files generated with that
# seed (python -m vip.data.generate). Model (module docstring): delayed, noisy velocity sense;
# position estimate integrated from it and drifting; prediction over the delay with an efference
# copy; pulses when the predicted command leaves a dead zone, with a refractory period; wrong-way
# pulses at low speed (direction confusion); motor noise, tremor, biodynamic feedthrough; saturation.
# Per-person values are drawn log-normally (SD 0.06) around these Bad group means
# (tuned in pyvip physics against the paper's Table 1); add any of them as a key to override it:
#   delay_s                  0.227    sensing-to-action delay (s)
#   vel_gain                 1        perceived/true velocity gain
#   vel_noise_deg_s          2.728    velocity-sense noise SD (deg/s)
#   drift_deg_sqrt_s         3.715    position-estimate random walk (deg/√s)
#   anchor_s                 0.769    residual orientation sense time constant (s)
#   predict_frac             0.982    prediction horizon / delay
#   efference_gain           0.802    weight of the efference copy of own deflections
#   gravity_belief_rad_s2    7.35     believed gravity constant (rad/s²)
#   joystick_belief_rad_s2   20       believed joystick gain (rad/s² per unit)
#   kp                       1.731    pulse gain on predicted θ (per rad)
#   kd                       0.4      pulse gain on predicted ω (per rad/s)
#   dead_zone                0.042    |command| below which no pulse starts
#   refractory_s             0.328    minimum time between pulse onsets (s)
#   pulse_s                  0.194    median pulse duration (s)
#   pulse_sd_log             0.3      log-normal SD of pulse duration
#   amp_noise                0.124    relative SD of pulse amplitude
#   motor_noise              0.02     additive motor noise SD per update
#   tremor                   0.007    resting tremor SD
#   saturation               1        deflection limit
#   confusion                0.058    P(wrong-way pulse) at zero speed
#   confusion_speed_deg_s    61.022   speed scale over which confusion fades (deg/s)
#   feedthrough_s            0.071    biodynamic drag of the stick per rad/s (capped at ±0.015)
name: human_bad
_target_: vip.data.synthetic.human_pilot
group: bad
person: 0              # index within the group (0 … 8 Good, 0 … 16 Medium, 0 … 7 Bad in the MARS population)
seed: 0                # population seed
sample_rate_hz: 50.0   # update rate; delays are in seconds
