#!/usr/bin/env python3
"""The Aliev–Panfilov ensemble as a user would write it in PyTorch: the reference that
`cardiobo bench simulate --export DIR` is compared against on the same GPU.

For every DIR/case_NxB.h5 (schema cardiobo.problem) it runs the same problem — operator, stimulus,
time step, model constants, B uniform θ fields, ECG at the sampling instants, activation and
repolarisation times — in float32 eager PyTorch, once with the operator as a sparse CSR tensor and
(when N×N fits) once dense, keeps the faster, and prints node-steps/s beside cardiobo's figure
from DIR/cardiobo_results.tsv and their ratio.

Usage: ap_torch.py DIR [--device cuda] [--repeats 1]
"""
import argparse
import csv
import os
import sys
import time

import h5py
import numpy as np
import torch


def load_problem(path):
    with h5py.File(path, "r") as f:
        schema = f["meta"].attrs["schema"]
        if isinstance(schema, bytes):
            schema = schema.decode()
        if schema != "cardiobo.problem":
            sys.exit(f"{path}: /meta schema is {schema!r}, not 'cardiobo.problem'")
        g = f["diffusion"]
        problem = {
            "indptr": g["indptr"][()], "indices": g["indices"][()], "data": g["data"][()],
            "transfer": f["transfer"][()],
            "onset": f["stimulus/onset"][()], "end": f["stimulus/end"][()], "amplitude": f["stimulus/amplitude"][()],
        }
        problem.update({k: f["problem"].attrs[k] for k in f["problem"].attrs})
    return problem


def simulate(p, operator, device):
    """du = ∇·D∇u + f(u, v), dv = g(u, v) (Aliev & Panfilov 1996) as cardiobo/aliev_panfilov_math.hpp
    steps it: per step the diffusion term once, then M forward-Euler sub-steps of dt/M of the
    reaction under it (M = 1: forward Euler); returns seconds of the timed run."""
    n, fields = len(p["onset"]), int(p["fields"])
    dt, steps, per_sample = float(p["dt"]), int(p["steps"]), int(p["steps_per_sample"])
    substeps = int(p.get("reaction_substeps", 1))  # problems exported before sub-steps: forward Euler
    h = dt / substeps
    k, e0, mu1, mu2 = (float(p[key]) for key in ("k", "epsilon0", "mu1", "mu2"))
    constant_epsilon, epsilon_constant = bool(p["constant_epsilon"]), float(p["epsilon_constant"])
    f32 = dict(dtype=torch.float32, device=device)
    onset, end, amplitude = (torch.tensor(p[key], **f32).unsqueeze(1) for key in ("onset", "end", "amplitude"))
    transfer = torch.tensor(p["transfer"], **f32)
    theta = torch.full((n, fields), float(p["theta"]), **f32)
    u = torch.zeros((n, fields), **f32)
    v = torch.zeros_like(u)
    activation = torch.full_like(u, float("nan"))
    repolarisation = torch.full_like(u, float("nan"))
    ecg = torch.empty((steps // per_sample + 1, transfer.shape[0], fields), **f32)
    ecg[0] = transfer @ u
    torch.cuda.synchronize() if device == "cuda" else None
    start = time.perf_counter()
    for step in range(steps):
        t = step * dt
        current = torch.where((onset <= t) & (end > t), amplitude, torch.zeros_like(amplitude))
        diffusion = operator @ u
        u_next = u
        for _ in range(substeps):
            du = -k * u_next * (u_next - theta) * (u_next - 1.0) - u_next * v + current
            epsilon = epsilon_constant if constant_epsilon else e0 + mu1 * v / (u_next + mu2)
            dv = epsilon * (-v - k * u_next * (u_next - theta - 1.0))
            v = v + h * dv
            u_next = u_next + h * (diffusion + du)
        up = (u < 0.5) & (u_next >= 0.5) & torch.isnan(activation)
        activation = torch.where(up, t + dt * (0.5 - u) / (u_next - u), activation)
        down = (u >= 0.5) & (u_next < 0.5) & ~torch.isnan(activation) & torch.isnan(repolarisation)
        repolarisation = torch.where(down, t + dt * (u - 0.5) / (u - u_next), repolarisation)
        u = u_next
        if (step + 1) % per_sample == 0:
            ecg[(step + 1) // per_sample] = transfer @ u
    torch.cuda.synchronize() if device == "cuda" else None
    seconds = time.perf_counter() - start
    if not torch.isfinite(ecg).all():
        sys.exit("the PyTorch reference diverged")
    return seconds


def operators(p, device):
    n = len(p["onset"])
    csr = torch.sparse_csr_tensor(torch.tensor(p["indptr"], dtype=torch.int64), torch.tensor(p["indices"], dtype=torch.int64),
                                  torch.tensor(p["data"], dtype=torch.float32), size=(n, n)).to(device)
    yield "sparse CSR", csr
    if n * n * 4 <= 2 << 30:
        yield "dense", csr.to_dense()


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", help="the --export folder of cardiobo bench simulate")
    parser.add_argument("--device", default="cuda")
    args = parser.parse_args()
    rows = list(csv.DictReader(open(os.path.join(args.folder, "cardiobo_results.tsv")), delimiter="\t"))
    if not rows:
        sys.exit(f"{args.folder}/cardiobo_results.tsv: no cases")
    print(f"PyTorch {torch.__version__} on {torch.cuda.get_device_name() if args.device == 'cuda' else 'cpu'}, float32 eager")
    print(f"{'case':>12} {'nnz/row':>7} {'torch operator':>14} {'torch n-s/s':>12} {'cardiobo n-s/s':>14} {'cardiobo/torch':>14}")
    for row in rows:
        p = load_problem(os.path.join(args.folder, f"case_{row['case']}.h5"))
        node_steps = len(p["onset"]) * int(p["steps"]) * int(p["fields"])
        best = None
        for name, operator in operators(p, args.device):
            simulate({**p, "steps": min(int(p["steps"]), 2 * int(p["steps_per_sample"]))}, operator, args.device)  # warm-up
            seconds = simulate(p, operator, args.device)
            if best is None or seconds < best[1]:
                best = (name, seconds)
        torch_speed = node_steps / best[1]
        cardiobo_speed = float(row["node_steps_per_s"])
        print(f"{row['case']:>12} {float(row['nnz_per_row']):7.1f} {best[0]:>14} {torch_speed:12.3g} {cardiobo_speed:14.3g} "
              f"{cardiobo_speed / torch_speed:14.1f}")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
