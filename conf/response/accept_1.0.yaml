# @package trial
# The default rule (conf/trial/default.yaml) with a pilot who accepts every suggestion
acceptance_prob: 1.0
