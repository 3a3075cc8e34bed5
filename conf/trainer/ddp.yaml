# several GPUs with DistributedDataParallel; the batch samplers shard themselves per rank
defaults:
  - default

accelerator: gpu
devices: 2
strategy: ddp
use_distributed_sampler: false
sync_batchnorm: false
