# relative paths are taken from the directory train.py was started in
data_dir: data/
# single runs go to <log_dir>/runs/<overrides>, sweeps to <sweep_dir>/<overrides>
log_dir: outputs/
sweep_dir: multirun/
# the run directory Hydra made for this job (tests set it to a temporary folder)
output_dir: ${hydra:runtime.output_dir}
