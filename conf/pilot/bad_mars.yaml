# The Bad MARS digital twin: the zoo model trained on MARS Bad data that `python -m vip.select_pilots` picked
# (k-means on solo-flight features; paper: MLP-B-0.5).
# Resolves through the registry alias bad_mars of the role model vip-twin-bad-mars, whose version
# points at the chosen network (the same alias is set on that network's own registered name).
name: bad_mars
_target_: vip.policies.dl.dl_policy
stochastic: true             # a twin samples its predictive distribution (people pulse; the mean does not)
spread: null                 # SD scale of the draws; null: the twin card's (vip/policies/twin_card.py), chosen by vip.select_pilots
model: models:/vip-twin-bad-mars@bad_mars
train_command: python -m vip.select_pilots   # named in the error when the twin is missing
