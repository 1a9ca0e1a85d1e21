# A synthetic disoriented human (vip.data.synthetic): person `person` of the Good group of
# population `seed` (the same person as in the generated files with that seed).
# Model: delayed velocity sense with noise, drifting integrated position estimate, prediction
# over the delay with an efference copy, pulses when the predicted command leaves a dead zone,
# direction confusion at low speed, motor noise, tremor, saturation. Group means (units in the
# names; d dimensionless) are vip.data.synthetic.GROUPS["good"]; each person is drawn around
# them with a log-normal spread; any PersonParams field given here overrides the drawn value.
name: human_good
_target_: vip.data.synthetic.human_pilot
group: good
person: 0
seed: 0
sample_rate_hz: 50.0
