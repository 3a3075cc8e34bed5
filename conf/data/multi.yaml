# two arms per episode: <paths.data_dir>/multi_<kinematics>.h5, split 'unseen'
# (train on pairs of 3- and 4-link arms, test on pairs of 5-link arms)
name: multi
file: multi_${kinematics.name}.h5
split: unseen
