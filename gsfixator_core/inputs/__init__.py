"""What the surgeon gives, read into the paper's terms: radiographs, their calibration and
landmarks, the measurements, the deformity in clinical words, the frame's offsets, ring
catalogues."""
