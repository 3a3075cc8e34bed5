# Slurm clusters (hydra-submitit-launcher), one job per sweep point:
#   python train.py -m hydra/launcher=submitit_slurm hydra.launcher.partition=gpu trainer=gpu ...
# Complete on its own: this file takes the place of the plugin's own `submitit_slurm` config.
_target_: hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
timeout_min: 120
cpus_per_task: 4
gpus_per_node: null
tasks_per_node: 1
mem_gb: 16
nodes: 1
name: ${hydra.job.name}
stderr_to_stdout: false
partition: null
qos: null
comment: null
constraint: null
exclude: null
gres: null
cpus_per_gpu: null
gpus_per_task: null
mem_per_gpu: null
mem_per_cpu: null
account: null
signal_delay_s: 120
# a preempted job resubmits itself and continues from its last checkpoint with resume=true
max_num_timeout: 0
additional_parameters: {}
array_parallelism: 256
setup: null
