# A synthetic disoriented human (vip.data.synthetic.SyntheticHuman): person `person` of the
# Good group of population `seed`, i.e. the same person as in files generated with that
# seed (python -m vip.data.generate). Model (module docstring): delayed, noisy velocity sense;
# position estimate integrated from it and drifting; prediction over the delay with an efference
# copy; pulses when the predicted command leaves a dead zone, with a refractory period; wrong-way
# pulses at low speed (direction confusion); motor noise, tremor, biodynamic feedthrough; saturation.
# Per-person values are drawn log-normally (SD 0.06) around these Good group means
# (tuned in pyvip physics against the paper's Table 1); add any of them as a key to override it:
#   delay_s                  0.21     sensing-to-action delay (s)
#   vel_gain                 1        perceived/true velocity gain
#   vel_noise_deg_s          5.961    velocity-sense noise SD (deg/s)
#   drift_deg_sqrt_s         4.554    position-estimate random walk (deg/√s)
#   anchor_s                 2.5      residual orientation sense time constant (s)
#   predict_frac             0.47     prediction horizon / delay
#   efference_gain           0.564    weight of the efference copy of own deflections
#   gravity_belief_rad_s2    7.35     believed gravity constant (rad/s²)
#   joystick_belief_rad_s2   20       believed joystick gain (rad/s² per unit)
#   kp                       0.866    pulse gain on predicted θ (per rad)
#   kd                       0.229    pulse gain on predicted ω (per rad/s)
#   dead_zone                0.04     |command| below which no pulse starts
#   refractory_s             0.121    minimum time between pulse onsets (s)
#   pulse_s                  0.154    median pulse duration (s)
#   pulse_sd_log             0.3      log-normal SD of pulse duration
#   amp_noise                0.114    relative SD of pulse amplitude
#   motor_noise              0.02     additive motor noise SD per update
#   tremor                   0.026    resting tremor SD
#   saturation               1        deflection limit
#   confusion                0.222    P(wrong-way pulse) at zero speed
#   confusion_speed_deg_s    37.404   speed scale over which confusion fades (deg/s)
#   feedthrough_s            0.037    biodynamic drag of the stick per rad/s (capped at ±0.015)
name: human_good
_target_: vip.data.synthetic.human_pilot
group: good
person: 0              # index within the group (0 … 8 Good, 0 … 16 Medium, 0 … 7 Bad in the MARS population)
seed: 0                # population seed
sample_rate_hz: 50.0   # update rate; delays are in seconds
