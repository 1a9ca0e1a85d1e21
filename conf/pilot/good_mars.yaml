# The Good MARS digital twin: the zoo model trained on MARS Good data that `python -m vip.select_pilots` picked
# (k-means on solo-flight features; paper: LSTM-G-0.2).
# Resolves through the registry alias good_mars of the role model vip-twin-good-mars, whose version
# points at the chosen network (the same alias is set on that network's own registered name).
name: good_mars
_target_: vip.policies.dl.dl_policy
stochastic: true             # a twin samples its predictive distribution (people pulse; the mean does not)
spread: null                 # SD scale of the draws; null: the twin card's (vip/policies/twin_card.py), chosen by vip.select_pilots
model: models:/vip-twin-good-mars@good_mars
train_command: python -m vip.select_pilots   # named in the error when the twin is missing
