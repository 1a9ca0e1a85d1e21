# No crash predictor: assistance is triggered by angle alone, |θ| > safe_deg.
name: none
_target_: null
safe_deg: 12.0
danger_deg: 15.0
threshold: 0.8
evaluate: gated
