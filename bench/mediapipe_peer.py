"""The peer for bench/vision.sh: MediaPipe 0.10.21 FaceMesh (the face_landmark.tflite shipped
in the wheel; FaceLandmarker's .task bundle is not on PyPI and nothing may be downloaded),
CPU, end to end on one clip: OpenCV decode + landmarks + the reference's gap and width.
Prints one JSON line: frames, fps, and r of its own gap/width against the reference CSV.

    python bench/mediapipe_peer.py CLIP.mp4 REFERENCE.csv
"""
import csv
import json
import sys
import time

import cv2
import mediapipe as mp
import numpy as np


def main(clip, ref):
    cap = cv2.VideoCapture(clip)
    mesh = mp.solutions.face_mesh.FaceMesh(
        static_image_mode=False, max_num_faces=1, refine_landmarks=False
    )
    gap, width = [], []
    t = time.perf_counter()
    while True:
        ok, bgr = cap.read()
        if not ok:
            break
        res = mesh.process(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
        if not res.multi_face_landmarks:
            gap.append(np.nan)
            width.append(np.nan)
            continue
        p = res.multi_face_landmarks[0].landmark
        d = lambda a, b: np.hypot(p[a].x - p[b].x, p[a].y - p[b].y)
        fw = d(234, 454)
        gap.append(d(13, 14) / fw)
        width.append(d(61, 291) / fw)
    dt = time.perf_counter() - t
    rows = list(csv.DictReader(open(ref)))
    n = min(len(rows), len(gap))
    g = np.array([float(r["gap"]) for r in rows[:n]])
    w = np.array([float(r["width"]) for r in rows[:n]])
    ok = ~np.isnan(np.array(gap[:n]))
    r_gap = np.corrcoef(np.array(gap[:n])[ok], g[ok])[0, 1]
    r_w = np.corrcoef(np.array(width[:n])[ok], w[ok])[0, 1]
    print(json.dumps({"peer": "mediapipe-facemesh-0.10.21", "clip": clip.split("/")[-1],
                      "frames": len(gap), "fps": round(len(gap) / dt),
                      "gap_r_vs_reference": round(float(r_gap), 3),
                      "width_r_vs_reference": round(float(r_w), 3)}))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
