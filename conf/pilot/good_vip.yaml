# The Good VIP digital twin: the selected Good architecture retrained on VIP data of 3 Good people (200 Hz)
# by `python -m vip.select_pilots`.
# Resolves through the registry alias good_vip of the role model vip-twin-good-vip, whose version
# points at the chosen network (the same alias is set on that network's own registered name).
name: good_vip
_target_: vip.policies.dl.dl_policy
stochastic: true             # a twin samples its predictive distribution (people pulse; the mean does not)
spread: null                 # SD scale of the draws; null: the twin card's (vip/policies/twin_card.py), chosen by vip.select_pilots
model: models:/vip-twin-good-vip@good_vip
train_command: python -m vip.select_pilots   # named in the error when the twin is missing
