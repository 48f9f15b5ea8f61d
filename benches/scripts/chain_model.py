#!/usr/bin/env python3
"""A planar chain of N bodies (docs/PERFORMANCE.md, "Large models"): body k from
x = 0.1·k to 0.1·(k+1) m, revolute joints about z, three markers a body (its proximal joint,
a point off u, a point off v) and the tip; plus a still trial of the reference pose
(TRC, mm) and zero torques (CSV, truth_loads.csv layout) for `kinecon simulate`.

    python3 benches/scripts/chain_model.py N FRAMES OUTDIR
"""
import json
import os
import sys


def main():
    n, frames, out = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
    os.makedirs(out, exist_ok=True)
    L = 0.1
    bodies, joints, markers = [], [], []
    for k in range(n):
        x0, x1 = L * k, L * (k + 1)
        bodies.append({
            "name": f"B{k}", "ri": [x0, 0, 0], "rj": [x1, 0, 0], "u": [0, 0, 1],
            "v": [0, 1, 0], "mass": 1.0, "com": [x0 + L / 2, 0, 0],
            "inertia": [[0.001, 0, 0], [0, 0.0013, 0], [0, 0, 0.0013]],
        })
        joints.append({
            "name": f"J{k}", "type": "revolute",
            "parent": "ground" if k == 0 else f"B{k-1}", "child": f"B{k}",
            "point": [x0, 0, 0], "axis": {"body": f"B{k}", "vector": "u"},
        })
        markers.append({"name": f"J{k}", "bodies": [f"B{k}"] if k == 0 else [f"B{k-1}", f"B{k}"],
                        "position": [x0, 0, 0]})
        markers.append({"name": f"B{k}_U", "bodies": [f"B{k}"], "position": [x0 + L / 2, 0, 0.05]})
        markers.append({"name": f"B{k}_V", "bodies": [f"B{k}"], "position": [x0 + L / 2, 0.05, 0]})
    markers.append({"name": "TIP", "bodies": [f"B{n-1}"], "position": [L * n, 0, 0]})
    model = {"name": f"chain{n}", "gravity": [0, 0, -9.81], "bodies": bodies,
             "joints": joints, "markers": markers, "forces": []}
    with open(os.path.join(out, "model.json"), "w") as f:
        json.dump(model, f)
    m = len(markers)
    pose = "\t".join(f"{p * 1000:.6f}" for mk in markers for p in mk["position"])
    with open(os.path.join(out, "markers.trc"), "w") as f:
        f.write("PathFileType\t4\t(X/Y/Z)\tmarkers.trc\n")
        f.write("DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\t"
                "OrigDataStartFrame\tOrigNumFrames\n")
        f.write(f"100\t100\t{frames}\t{m}\tmm\t100\t1\t{frames}\n")
        f.write("Frame#\tTime\t" + "\t\t\t".join(mk["name"] for mk in markers) + "\n")
        f.write("\t\t" + "\t".join(f"X{i+1}\tY{i+1}\tZ{i+1}" for i in range(m)) + "\n\n")
        for k in range(frames):
            f.write(f"{k+1}\t{k/100:.6f}\t{pose}\n")
    with open(os.path.join(out, "torques.csv"), "w") as f:
        f.write("time," + ",".join(f"J{k}_tau" for k in range(n)) + "\n")
        zeros = ",".join("0" for _ in range(n))
        for k in range(frames):
            f.write(f"{k/100},{zeros}\n")


if __name__ == "__main__":
    main()
