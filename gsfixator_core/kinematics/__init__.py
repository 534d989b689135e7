"""The kinematics of the 3-3 and 6-6 platforms: the mounting cases (inverse kinematics),
Newton's direct kinematics, every assembly mode, and the n-step motion of the correction."""
