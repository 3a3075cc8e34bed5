# single-object episodes of <paths.data_dir>/<kinematics>.h5, split 'seen'
name: seen
file: ${kinematics.name}.h5
split: seen
