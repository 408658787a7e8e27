#!/usr/bin/env python3
"""Golden values for tests/distortion.rs: OpenCV's own distortion of a few normalized points.

For each model and coefficient set, the ideal normalized points (x, y) = (X/Z, Y/Z) are distorted
by OpenCV with the identity camera matrix, so the output is the distorted normalized point:
cv2.projectPoints for plumb_bob and rational_polynomial, cv2.fisheye.distortPoints for
equidistant (and cv2.fisheye.projectPoints, which must agree). Made once and committed:

    python3 -m venv /tmp/cv-venv && /tmp/cv-venv/bin/pip install opencv-python-headless numpy
    /tmp/cv-venv/bin/python scripts/opencv_golden.py > tests/data/opencv_distortion_golden.json
"""

import json
import sys

import cv2
import numpy as np

POINTS = [
    (0.0, 0.0),
    (0.1, 0.0),
    (0.0, -0.2),
    (0.3, 0.2),
    (-0.45, 0.35),
    (0.6, -0.45),
    (-0.05, -0.61),
    (0.8, 0.55),
]

# Coefficients in ROS CameraInfo `D` order, which is OpenCV's:
# plumb_bob [k1, k2, p1, p2, k3]; rational_polynomial [k1, k2, p1, p2, k3, k4, k5, k6];
# equidistant [k1, k2, k3, k4].
CASES = [
    ("plumb_bob", [-0.28, 0.07, 0.0012, -0.0007, -0.008]),
    ("plumb_bob", [0.2624, -0.9531, -0.0054, 0.0026, 1.1633]),
    ("plumb_bob", [0.05, -0.02, 0.003, 0.002, 0.001]),
    ("rational_polynomial", [2.0, 0.5, 0.001, -0.0012, 0.02, 2.3, 1.0, 0.1]),
    ("rational_polynomial", [0.42, -0.09, 0.0011, -0.0013, 0.004, 0.78, 0.05, 0.012]),
    ("rational_polynomial", [-0.35, 0.12, -0.002, 0.001, -0.02, 0.1, -0.04, 0.01]),
    ("equidistant", [-0.013, 0.045, -0.05, 0.02]),
    ("equidistant", [0.1, -0.05, 0.01, -0.002]),
]

EYE = np.eye(3, dtype=np.float64)
ZERO3 = np.zeros((3, 1), dtype=np.float64)


def distort(model, coefficients, points):
    ideal = np.array(points, dtype=np.float64)
    d = np.array(coefficients, dtype=np.float64)
    if model == "equidistant":
        out = cv2.fisheye.distortPoints(ideal.reshape(-1, 1, 2), EYE, d.reshape(4, 1)).reshape(-1, 2)
        object_points = np.hstack([ideal, np.ones((len(ideal), 1))]).reshape(-1, 1, 3)
        projected, _ = cv2.fisheye.projectPoints(object_points, ZERO3, ZERO3, EYE, d.reshape(4, 1))
        assert np.allclose(out, projected.reshape(-1, 2), rtol=0, atol=1e-12), (out, projected)
        return out
    object_points = np.hstack([ideal, np.ones((len(ideal), 1))]).reshape(-1, 1, 3)
    out, _ = cv2.projectPoints(object_points, ZERO3, ZERO3, EYE, d)
    return out.reshape(-1, 2)


def main():
    cases = []
    for model, coefficients in CASES:
        distorted = distort(model, coefficients, POINTS)
        cases.append(
            {
                "model": model,
                "coefficients": coefficients,
                "ideal": [list(p) for p in POINTS],
                "distorted": [[float(v) for v in p] for p in distorted],
            }
        )
    json.dump(
        {
            "made_by": "/tmp/cv-venv/bin/python scripts/opencv_golden.py > tests/data/opencv_distortion_golden.json",
            "opencv": cv2.__version__,
            "numpy": np.__version__,
            "cases": cases,
        },
        sys.stdout,
        indent=1,
    )
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
