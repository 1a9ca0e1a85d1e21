# SLURM through submitit: the sweep becomes one job array, one array task per cell.
#   python -m vip.run -m experiment=smoke hydra/launcher=slurm \
#       hydra.launcher.partition=cpu hydra.launcher.timeout_min=30 hydra.launcher.array_parallelism=64
# Same keys as Hydra's `submitit_slurm`; run
# the command on a login node, from a checkout and venv that the compute nodes can see.
_target_: hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher
submitit_folder: ${hydra.sweep.dir}/.submitit/%j   # sbatch script, logs and pickles (must be on a shared filesystem)
partition: null                # sbatch --partition; null: the cluster's default partition
timeout_min: 60                # sbatch --time, in minutes; a cell with analytic policies needs < 1
array_parallelism: 32          # at most this many array tasks running at once (sbatch --array=...%N)
cpus_per_task: 1               # one core per cell: the engine and torch run single-threaded per job
mem_gb: 4                      # sbatch --mem, in GB per node
gpus_per_node: null
tasks_per_node: 1
nodes: 1
name: ${hydra.job.name}
stderr_to_stdout: false
account: null                  # sbatch --account
qos: null                      # sbatch --qos
comment: null
constraint: null
exclude: null
gres: null
cpus_per_gpu: null
gpus_per_task: null
mem_per_gpu: null
mem_per_cpu: null
signal_delay_s: 120            # USR1 this many seconds before the time limit
max_num_timeout: 0             # resubmissions after a timeout (cells do not checkpoint: keep 0)
additional_parameters: {}      # any other sbatch option, e.g. {mail-type: END, mail-user: me@example.org}
setup:                         # shell lines run in the sbatch script before the job starts
  - export MLFLOW_DISABLE_TELEMETRY=true
  - export OMP_NUM_THREADS=1
