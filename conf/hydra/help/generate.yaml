# `python -m vip.data.generate --help` (selected in conf/generate.yaml). No "$" in the text:
# Hydra fills $-names (string.Template) and would fail on any other.
app_name: vip.data.generate
header: "vip.data.generate: the synthetic MARS and VIP populations in the published file schema"
footer: "The composed config: --cfg job. Hydra's own flags: --hydra-help."
template: |-
  ${hydra.help.header}

  Writes out_dir/mars/{data_all,overall_proficiency}.csv (34 people, 2 days × 20 × 100 s, 50 Hz)
  and out_dir/vip/ (31 people, 12 × 30 s, 200 Hz); equal seeds give identical files, so a real
  data_all.csv can replace the synthetic one with no other change.

  Usage: python -m vip.data.generate [key=value ...]

  Config groups (group=option, conf/<group>/<option>.yaml):
    physics@mars_physics   mars_device (default: the MARS with its control box's limits) | mars

  Key overrides:
    size=full              full (34 + 31 people, ~40 s) | quick (a few people, for tests)
    seed=0                 population seed: per-person parameters and every trial's noise
    out_dir=outputs/data   where the files go
    pilot_rate_hz=50       the synthetic people's update rate

  Examples:
    python -m vip.data.generate size=quick out_dir=/tmp/data

  ${hydra.help.footer}
