# single-object episodes of <paths.data_dir>/<kinematics>.h5, split 'unseen'
name: unseen
file: ${kinematics.name}.h5
split: unseen
