"""Radiographs: uploaded, de-identified and stored insert-only; landmarks on an AP and a
lateral view measured into the deformity and the frame offsets (docs/radiographs.md)."""
