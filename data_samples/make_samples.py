"""Regenerate the sample `.skeleton` files in this folder (deterministic: same files every run).

    python data_samples/make_samples.py

Each file holds one synthetic sequence of `minigan.data.synthetic`, written in the NTU RGB+D text
format by `minigan.data.ntu.write_skeleton_file`. Setup number S999 does not exist in NTU RGB+D
(its setups are S001-S032), so these names cannot be mistaken for real recordings.
"""
import pathlib

import numpy as np

from minigan.data import ntu, synthetic

HERE = pathlib.Path(__file__).resolve().parent
ACTIONS = (8, 9, 10, 23, 24, 26, 27, 43)  # eight of the synthetic actions, one file each
FRAME_STEP = 3  # keep every third frame (10 fps): a third of the size, still a whole motion
DECIMALS = 5  # 10 micrometres; Kinect's own precision is far coarser, and the files stay small


def sample_name(action, performer):
    return f"S999C001P{performer:03d}R001A{action:03d}"


def main():
    rng = np.random.default_rng(2020)
    for performer, action in enumerate(ACTIONS, start=1):
        seq = synthetic.generate_sequence(action, rng)[::FRAME_STEP]  # (T, 25, 3) metres
        seq = np.round(seq.astype(np.float64), DECIMALS)
        skeleton = ntu.skeleton_file_from_joints(seq, body_id=72057594037900000 + performer, rng=rng)
        path = HERE / f"{sample_name(action, performer)}.skeleton"
        ntu.write_skeleton_file(path, skeleton)
        print(f"{path.name}: {len(seq)} frames, {path.stat().st_size / 1e3:.0f} kB")


if __name__ == "__main__":
    main()
