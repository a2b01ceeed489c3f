#!/usr/bin/env python3
"""The VAE training as a user would write it in PyTorch: the reference that
`cardiobo bench train --export DIR` is compared against on the same GPU.

It reads DIR/cardiobo_train.tsv (cardiobo's figures and the run's shape: N, H, d, activation,
likelihood, samples, batch, epochs, measured epochs) and trains the same network — encoder
N → H → H → (μ, log σ²), decoder d → H → H → N, −ELBO with the analytic KL and the
reparameterisation, Adam (lr 1e-3, β 0.9/0.999, ε 1e-8) — in float32 eager PyTorch (TF32 off),
on masks of the same shape kept on the GPU, timed the same way: a warm-up of a few batches, then
whole epochs (shuffled batches of the training split, then the validation split in chunks of 1024
without gradients), each ended by a synchronisation. Prints its samples/s beside cardiobo's and
the ratio cardiobo/torch.

Usage: vae_torch.py DIR [--device cuda] [--measure-epochs K]
"""
import argparse
import csv
import math
import os
import sys
import time

import torch
from torch import nn
import torch.nn.functional as F


def activation_module(name):
    return {"sigmoid": nn.Sigmoid, "elu": nn.ELU, "softplus": nn.Softplus}[name]()


class Vae(nn.Module):
    """The paper's architecture (docs/vae.md); Glorot-uniform weights and zero biases, as
    cardiobo initialises them."""

    def __init__(self, n, h, d, activation):
        super().__init__()
        self.d = d
        self.encoder = nn.Sequential(nn.Linear(n, h), activation_module(activation), nn.Linear(h, h),
                                     activation_module(activation), nn.Linear(h, 2 * d))
        self.decoder = nn.Sequential(nn.Linear(d, h), activation_module(activation), nn.Linear(h, h),
                                     activation_module(activation), nn.Linear(h, n))
        for module in self.modules():
            if isinstance(module, nn.Linear):
                nn.init.xavier_uniform_(module.weight)
                nn.init.zeros_(module.bias)

    def loss(self, x, likelihood):
        """Mean per-sample −ELBO = reconstruction + KL (Kingma & Welling 2014, Eq. 10), as
        cardiobo/vae_math.hpp: binary cross-entropy with logits, or ½ squared error."""
        head = self.encoder(x)
        mean, log_variance = head[:, :self.d], head[:, self.d:]
        z = mean + torch.exp(0.5 * log_variance) * torch.randn_like(mean)
        out = self.decoder(z)
        if likelihood == "bernoulli":
            reconstruction = F.binary_cross_entropy_with_logits(out, x, reduction="sum")
        else:
            reconstruction = 0.5 * ((out - x) ** 2).sum()
        kl = 0.5 * (mean ** 2 + torch.exp(log_variance) - 1.0 - log_variance).sum()
        rows = x.shape[0]
        return reconstruction / rows, kl / rows


def synthetic_masks(samples, n, device, generator):
    """Masks of cardiobo's bench shape: one run of consecutive nodes covering 2–40% of N per
    sample (the values do not change the arithmetic), stored as uint8 on the device."""
    smallest, largest = max(1, n // 50), max(max(1, n // 50), 2 * n // 5)
    size = torch.randint(smallest, largest + 1, (samples, 1), generator=generator)
    start = (torch.rand((samples, 1), generator=generator) * (n - size + 1)).floor().long()
    nodes = torch.arange(n).unsqueeze(0)
    return ((nodes >= start) & (nodes < start + size)).to(torch.uint8).to(device)


def run_epoch(model, optimiser, data, train_rows, validation_rows, batch, likelihood, device):
    """One epoch as cardiobo times it; returns (training seconds, validation seconds, mean loss)."""
    sync = torch.cuda.synchronize if device == "cuda" else (lambda: None)
    sync()
    start = time.perf_counter()
    order = train_rows[torch.randperm(len(train_rows), device=device)]
    total = torch.zeros((), device=device)
    for first in range(0, len(order), batch):
        rows = order[first:first + batch]
        x = data[rows].float()
        reconstruction, kl = model.loss(x, likelihood)
        loss = reconstruction + kl
        optimiser.zero_grad(set_to_none=True)
        loss.backward()
        optimiser.step()
        total += loss.detach() * len(rows)
    sync()
    train_seconds = time.perf_counter() - start
    start = time.perf_counter()
    with torch.no_grad():
        for first in range(0, len(validation_rows), 1024):
            x = data[validation_rows[first:first + 1024]].float()
            model.loss(x, likelihood)
    sync()
    return train_seconds, time.perf_counter() - start, float(total) / len(order)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", help="the --export folder of cardiobo bench train")
    parser.add_argument("--device", default="cuda")
    parser.add_argument("--measure-epochs", type=int, default=None, help="default: cardiobo's count")
    args = parser.parse_args()
    rows = list(csv.DictReader(open(os.path.join(args.folder, "cardiobo_train.tsv")), delimiter="\t"))
    if not rows:
        sys.exit(f"{args.folder}/cardiobo_train.tsv: no figures")
    row = rows[0]
    # cardiobo computes in full float32; so must the reference (TF32 would be a different arithmetic).
    torch.backends.cuda.matmul.allow_tf32 = False
    torch.backends.cudnn.allow_tf32 = False
    device = args.device
    n, h, d = int(row["nodes"]), int(row["hidden"]), int(row["latent"])
    samples, batch, epochs = int(row["samples"]), int(row["batch"]), int(row["epochs"])
    validation = int(row["validation_samples"])
    measure = args.measure_epochs or int(row["measure_epochs"])
    generator = torch.Generator().manual_seed(1)
    data = synthetic_masks(samples, n, device, generator)
    permutation = torch.randperm(samples, generator=generator).to(device)
    validation_rows, train_rows = permutation[:validation], permutation[validation:]
    model = Vae(n, h, d, row["activation"]).to(device)
    optimiser = torch.optim.Adam(model.parameters(), lr=1e-3, betas=(0.9, 0.999), eps=1e-8)
    name = torch.cuda.get_device_name() if device == "cuda" else "cpu"
    print(f"PyTorch {torch.__version__} on {name}, float32 eager (TF32 off): N = {n}, H = {h}, d = {d}, "
          f"{row['activation']} + {row['likelihood']}, {samples} samples ({len(train_rows)} train, {validation} "
          f"validation), batch {batch}")

    # Warm-up, as cardiobo's: a few batches (cuBLAS heuristics, allocator, Adam state).
    warm = train_rows[: 4 * batch + batch // 2]
    run_epoch(model, optimiser, data, warm, validation_rows[:1024], batch, row["likelihood"], device)

    print(f"{'epoch':>6} {'train s':>12} {'validation s':>14} {'samples/s':>12} {'loss':>10}")
    train_total = validation_total = 0.0
    for epoch in range(1, measure + 1):
        train_seconds, validation_seconds, loss = run_epoch(model, optimiser, data, train_rows, validation_rows, batch,
                                                            row["likelihood"], device)
        if not math.isfinite(loss):
            sys.exit("the PyTorch reference diverged")
        train_total += train_seconds
        validation_total += validation_seconds
        print(f"{epoch:6d} {train_seconds:12.3f} {validation_seconds:14.3f} {len(train_rows) / train_seconds:12.4g} "
              f"{loss:10.4g}")
        sys.stdout.flush()
    per_epoch_train, per_epoch = train_total / measure, (train_total + validation_total) / measure
    torch_speed = len(train_rows) / per_epoch_train
    cardiobo_speed = float(row["samples_per_s"])
    print(f"torch: {torch_speed:.4g} training samples/s, {per_epoch:.3f} s per epoch, "
          f"projected {epochs} epochs in {per_epoch * epochs:.1f} s")
    print(f"cardiobo ({row['device']}): {cardiobo_speed:.4g} training samples/s, "
          f"{float(row['seconds_per_epoch']):.3f} s per epoch, projected {float(row['projected_total_s']):.1f} s")
    print(f"cardiobo/torch: {cardiobo_speed / torch_speed:.2f} (training samples/s), "
          f"{per_epoch * epochs / float(row['projected_total_s']):.2f} (whole run)")


if __name__ == "__main__":
    main()
