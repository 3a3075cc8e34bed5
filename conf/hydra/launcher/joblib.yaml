# Local parallel sweeps (hydra-joblib-launcher):
#   python train.py -m hydra/launcher=joblib hydra.launcher.n_jobs=2 model=lstm_baseline,transformer
# Complete on its own: this file takes the place of the plugin's own `joblib` config.
_target_: hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher
n_jobs: 2
backend: null
prefer: processes
require: null
verbose: 0
timeout: null
pre_dispatch: 2*n_jobs
batch_size: auto
temp_folder: null
max_nbytes: null
mmap_mode: r
