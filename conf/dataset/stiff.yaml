# Bodies that barely bend: one long planar serial chain (10 to 15 links) per episode whose
# joints move only a few degrees about a bent start posture. Keypoints far apart
# along the chain then keep their distance almost as well as a link does; what still tells
# links apart is that a link is short next to the object and joins neighbours.
name: stiff
kinematics: fixed
n_objects: 1
# no chain14: its tbar variant (a stem and two bar ends at the tip) is the graph of chain15's
# fork, which would put an unseen test graph into training
families: [chain10, chain11, chain12, chain13, chain15]
extra_families:  # chain6 ... chain12 are in the registry
  chain13: {n_links: 13}
  chain15: {n_links: 15}
episodes_per_structure: 100
motion_scale: 0.04      # of the usual tip-path and posture amplitudes
min_joint_range: 0.01   # rad (0.6 deg): every hinge still moves
max_joint_range: 0.15   # rad (8.6 deg): and none moves more
unseen_test_links: [15]  # split 'unseen' tests on 15-link chains, trains on 10 to 13 links
seen_test_per_structure: 15
val_fraction: 0.1
