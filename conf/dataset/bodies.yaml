# The 'bodies' setting: one walking body per episode (arms/bodies.py, body_motion.py,
# body_episodes.py): people, four-legged animals and random trees between them, a free root,
# ball and hinge joints, keypoints at the joints (x-y-z; with camera=tilted one camera's image).
name: bodies
kinematics: fixed  # bodies are rigid segments (dynamic is refused)
n_objects: 1  # one body per episode (more are refused)
# human (sub-structures spine, toes), quadruped (tailless, tail), tree (two_legs, four_legs,
# six_legs); the sub-structures take turns within a family
families: [human, quadruped, tree]
extra_families: {}
episodes_per_structure: 334  # 1002 episodes
unseen_test_links: []
# split 'unseen' tests on these families and trains on the rest: a body plan never seen
unseen_test_families: [quadruped]
seen_test_per_structure: 40  # split 'seen': test episodes per family (12 %)
val_fraction: 0.1  # validation share carved from train (per family)
# every ball and hinge turns at least this much in an episode (rad); the arms' default is 0.3
min_joint_range: 0.15
sizes:  # m, uniform: a person's height, an animal's shoulder height, a tree's leg length
  human: [1.5, 1.95]
  quadruped: [0.3, 1.5]
  tree: [0.3, 1.2]
proportions: 0.1  # every segment length times 1 +- this (both sides alike)
reach_probability: 0.5  # share of people whose hand reaches for targets (inverse kinematics)
# share of people whose collar bones keep one pose (shoulders and thorax one rigid part, as in
# motion-capture skeletons whose clavicles barely turn); 0: every girdle moves with the arms
still_girdle: 0.0
# share of people whose limbs pass through big poses beside the gait (knees lifted high, arms
# raised forward or sideways, the trunk bowed: arms.body_motion.BIG_MOVES); 0: gait and reach
big_moves: 0.0
# share of people whose spine and base of the neck keep one pose (pelvis, hips, thorax and neck
# one rigid part, as in a captured walk whose spine barely bends); 0: every trunk bends
still_trunk: 0.0
# share of people whose thorax keypoint sits lower on the chest, below the balls of the collar
# bones and the lower neck (a skeleton's mid-chest joint; drawn last); 0: at the shoulders' base
low_thorax: 0.0
# share of people whose pelvis keypoint sits higher above the hip joints, 30-50 % of the thigh's
# length (a motion-capture root in the pelvis; drawn after the thorax); 0: 0-7.5 % of the height
high_pelvis: 0.0
