# The human-subject study without people (vip/hitl_sim.py, `make hitl-sim`):
#   python -m vip.hitl_sim [study=hitl_sim] [key=value ...]
# conf/play.yaml's settings (the sessions run through vip.play's code) on a simulated clock,
# headless, prompts answered by the synthetic person; `finetune` is how vip.finetune refits each
# coached assistant between the sessions (conf/finetuning/default.yaml: finetune.bc.epochs=...).
defaults:
  - play
  - study: hitl_sim              # a study with a `simulation` section: who plays each participant
  - finetuning@finetune: default
  - _self_
  - override hydra/help: hitl_sim   # python -m vip.hitl_sim --help (conf/hydra/help/hitl_sim.yaml)

clock: fake                    # simulated time: a session takes seconds, not its 30-s trials
headless: true                 # SDL's dummy display (study.simulation.render: false draws nothing)
prompts: true                  # "Press space" prompts, answered by synthetic SPACE presses
pause_on_crash: false
fps: ${study.simulation.fps}   # rendered frames per simulated second

hydra:
  run:
    dir: outputs/hitl_sim-runs/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  job:
    chdir: false
  output_subdir: null
