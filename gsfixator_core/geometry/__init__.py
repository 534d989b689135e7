"""The frame's geometry: rotations in the paper's convention and the strut joints of a frame."""
