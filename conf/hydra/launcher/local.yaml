# submitit's local executor: every job of the sweep is a separate Python process on this machine,
# all started at once (there is no parallelism limit; keep local sweeps small).
#   python -m vip.run -m experiment=smoke hydra/launcher=local
# Same keys as Hydra's `submitit_local`.
_target_: hydra_plugins.hydra_submitit_launcher.submitit_launcher.LocalLauncher
submitit_folder: ${hydra.sweep.dir}/.submitit/%j   # per-job pickles and logs; %j = the job's PID
timeout_min: 60                # a job is killed after this many minutes
cpus_per_task: null
gpus_per_node: null
tasks_per_node: 1
mem_gb: null
nodes: 1
name: ${hydra.job.name}
stderr_to_stdout: false
