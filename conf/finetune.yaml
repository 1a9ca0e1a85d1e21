# Fine-tune a study assistant on its session-1 coaching disagreements (vip/finetune.py, vip/finetuning/):
#   python -m vip.finetune assistant=A data=outputs/human_ai [study=human_ai] [target=human]
# `assistant=` and `data=` are this command's spellings of assistant_key and data_dir (vip.finetune).
defaults:
  - physics: pyvip
  - tracking: local
  - study: human_ai
  - finetuning: default          # the target, the fit's budget per kind, the solo flights (at the top level)
  - _self_
  - override hydra/help: finetune   # python -m vip.finetune --help (conf/hydra/help/finetune.yaml)

assistant_key: ???             # `assistant=` on the command line: a key of study.assistants
data_dir: ${study.out_dir}     # `data=` on the command line: the study's output folder
tracking:
  experiment: ${study.name}    # the study's own experiment (human_ai; hitl_sim for make hitl-sim)

hydra:
  run:
    dir: outputs/finetune/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  sweep:
    dir: outputs/finetune-multirun/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
    subdir: ${hydra.job.num}
  job:
    chdir: false
  output_subdir: null
