# @package trial
# The default rule (conf/trial/default.yaml) with a pilot who accepts half of the suggestions
acceptance_prob: 0.5
