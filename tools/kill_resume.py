#!/usr/bin/env python3
"""Kill-and-resume harness: SIGKILLs `cardiobo train`, `estimate` and `experiment` at random
moments, resumes each, and checks that the result equals an uninterrupted run's bit for bit and that
no file at an output path is ever a damaged HDF5 (docs/reliability.md).

    tools/kill_resume.py                       # 20 trials of each job at CI size, in a temp folder
    tools/kill_resume.py --trials 3 --jobs estimate --seed 7 --work /tmp/kr

For each job: one uninterrupted reference run (its wall time T), then per trial a fresh output,
a SIGKILL at a uniform moment in [0.02 T, 0.98 T] (a second one, during the resume, in every
third trial), then resume runs until one finishes (a first run that ends before its kill is tried again, with
T set to its time, up to three times). After every kill each HDF5 file at an output
path (the result, the checkpoint, a study's run files; not the `.tmp` temporaries) must open and
read whole, and after the last resume the result must equal the reference's: every dataset and
every attribute except wall times, dates and the commit stamp. Exit status 1 when any trial fails.
The job experiment-moved is the study continued on another machine: after each kill its output
folder goes through a tar archive into a new folder beside fresh copies of the inputs, as
tools/round.sh carries a study from one GPU allocation to the next.
"""

import argparse
import os
import random
import shutil
import signal
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SHORT = ["--set", "time.duration_ms=60"]
STUDY = """name: kill
snr_db: 20
seed: 7
batch: 1
reference: bo
simulation: {time: {duration_ms: 60}}
hearts:
  - {name: small, heart: heart.h5, vae: vae.h5}
cases:
  list:
    - {id: lateral, heart: small, segments: [5, 6, 11, 12]}
  generate: {per_heart: 1, min_fraction: 0.05, max_fraction: 0.25, max_segments: 3, seed: 3}
methods:
  - {name: bo, kind: bo-vae, acquisition: ei-post1, budget: 16}
  - {name: fs, kind: fs, budget: 40}
  - {name: fh, kind: fh, budget: 24, initial_partitions: 4, per_partition: 5, max_active: 4, min_partition_nodes: 20}
"""
# Attributes that differ between two identical computations.
VOLATILE_ATTRIBUTES = {"created_utc", "cardiobo_commit"}


def volatile(name):
    return name in VOLATILE_ATTRIBUTES or "seconds" in name


def run(cardiobo, arguments, cwd):
    done = subprocess.run([cardiobo, "-q", *arguments], cwd=cwd, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"kill_resume: {' '.join(arguments)} failed:\n{done.stderr}")


def make_inputs(cardiobo, folder):
    """A 600-node prepared heart, a small dataset and VAE, a measurement: what the CI tests use."""
    folder.mkdir(parents=True, exist_ok=True)
    if (folder / "done").exists():
        return
    run(cardiobo, ["geometry", "--nodes", "600", "-o", "heart.h5"], folder)
    run(cardiobo, ["prepare", "heart.h5", "--set", "conductivity.calibrate=false"], folder)
    run(cardiobo, ["dataset", "heart.h5", "-o", "train.h5", "--samples", "1500", "--seed", "2"], folder)
    run(cardiobo, ["train", "heart.h5", "train.h5", "-o", "vae.h5", "--epochs", "4", "--hidden", "64", "--seed", "3"], folder)
    run(cardiobo, ["synth", "heart.h5", "--infarct", "segments=7,8 theta=0.5", *SHORT, "--seed", "4", "-o", "measured.h5"],
        folder)
    (folder / "study.yaml").write_text(STUDY)
    (folder / "done").write_text("ok\n")


class Job:
    """A command, how to resume it, and where its outputs are. A job that @p moves resumes after
    each kill on "another node": a fresh folder with its own copy of the inputs at another path,
    and the output folder brought over through a tar archive, as tools/round.sh carries a study
    between machines."""

    def __init__(self, name, command, resume, outputs, result, moves=False):
        self.name, self.command, self.resume, self.outputs, self.result = name, command, resume, outputs, result
        self.moves = moves


def jobs(inputs):
    i = str(inputs)
    return {
        "train": Job("train",
                     lambda out: ["train", f"{i}/heart.h5", f"{i}/train.h5", "-o", f"{out}/vae.h5", "--epochs", "15",
                                  "--hidden", "64", "--seed", "5"],
                     ["--resume"], lambda out: [Path(out) / "vae.h5", Path(out) / "vae.h5.checkpoint.h5"],
                     lambda out: [Path(out) / "vae.h5"]),
        "estimate": Job("estimate",
                        lambda out: ["estimate", f"{i}/heart.h5", f"{i}/vae.h5", "--ecg", f"{i}/measured.h5", *SHORT,
                                     "--budget", "40", "--batch", "2", "--seed", "5", "-o", f"{out}/estimate.h5"],
                        ["--resume"], lambda out: [Path(out) / "estimate.h5", Path(out) / "estimate.h5.checkpoint.h5"],
                        lambda out: [Path(out) / "estimate.h5"]),
        "experiment": Job("experiment",
                          lambda out: ["experiment", f"{i}/study.yaml", "--checkpoint-interval", "0", "-o", f"{out}/study"],
                          [], lambda out: sorted(Path(out).rglob("*.h5")), study_result),
        "experiment-moved": Job("experiment-moved",
                                lambda out: ["experiment", f"{out}/inputs/study.yaml", "--checkpoint-interval", "0",
                                             "-o", f"{out}/study"],
                                [], lambda out: sorted((Path(out) / "study").rglob("*.h5")), study_result, moves=True),
    }


def study_result(out):
    return [Path(out) / "study" / "results.h5", *sorted((Path(out) / "study" / "runs").rglob("*.h5"))]


def place_inputs(job, inputs, out):
    """A moving job's copy of the inputs, inside its own folder."""
    if job.moves:
        shutil.copytree(inputs, Path(out) / "inputs")


def move(job, inputs, out, hop):
    """The folder the job resumes in after its @p hop-th kill: new inputs, the output through tar."""
    moved = out.with_name(f"{out.name}-node{hop}")
    moved.mkdir()
    place_inputs(job, inputs, moved)
    archive = out.with_name(f"{out.name}-node{hop}.tar.gz")
    with tarfile.open(archive, "w:gz") as packed:
        if (out / "study").exists():  # a kill before the study made its folder carries nothing
            packed.add(out / "study", arcname="study")
    with tarfile.open(archive) as packed:
        packed.extractall(moved)
    archive.unlink()
    return moved


def damaged(path):
    """Why @p path is not a readable HDF5 file, or None."""
    try:
        with h5py.File(path, "r") as f:
            def read(_, obj):
                if isinstance(obj, h5py.Dataset):
                    obj[()]
            f.visititems(read)
    except Exception as e:  # noqa: BLE001 — any failure to read is what is looked for
        return str(e)
    return None


def fingerprint(path):
    """Every dataset and non-volatile attribute of @p path, by name."""
    out = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            for key, value in obj.attrs.items():
                if not volatile(key):
                    out[f"{name}@{key}"] = np.asarray(value).tobytes() if not isinstance(value, str) else value
            if isinstance(obj, h5py.Dataset) and not volatile(name.rsplit("/", 1)[-1]):
                out[name] = np.asarray(obj[()]).tobytes()
        for key, value in f.attrs.items():
            if not volatile(key):
                out[f"@{key}"] = value
        f.visititems(visit)
    return out


def differences(a, b):
    keys = sorted(set(a) | set(b))
    return [k for k in keys if a.get(k) != b.get(k)]


def start(cardiobo, arguments):
    return subprocess.Popen([cardiobo, "-q", *arguments], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


def kill_at(process, seconds):
    """SIGKILLs @p process after @p seconds unless it ends first; True when it was killed."""
    try:
        process.wait(timeout=seconds)
        return False
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait()
        return True


def results_of(job, out):
    return {str(p.relative_to(out)): fingerprint(p) for p in job.result(out)}


def trial(cardiobo, job, inputs, out, reference, wall, rng, second_kill):
    """One kill (two with @p second_kill: the first resume is killed too) and the resumes that
    follow; returns the kills that hit a running process, the problems (none: identical), and the
    first run's wall time when it finished before its kill (None otherwise)."""
    problems = []

    def check_outputs():
        for path in job.outputs(out):
            if path.exists() and not path.name.endswith(".tmp"):
                why = damaged(path)
                if why:
                    problems.append(f"{path.relative_to(out)} damaged after a kill: {why}")

    out.mkdir(parents=True)
    place_inputs(job, inputs, out)
    began = time.monotonic()
    process = start(cardiobo, job.command(out))
    killed = kill_at(process, rng.uniform(0.02, 0.98) * wall)
    finished_in = None if killed else time.monotonic() - began
    kills = int(killed)
    resumes = 0
    while killed:
        check_outputs()
        if resumes == 3:
            problems.append("three resumes did not finish")
            return kills, problems, finished_in
        resumes += 1
        if job.moves:
            out = move(job, inputs, out, resumes)
        process = start(cardiobo, job.command(out) + job.resume)
        killed = second_kill and kills == 1 and kill_at(process, rng.uniform(0.02, 0.5) * wall)
        kills += int(killed)
    _, err = process.communicate()
    if process.returncode != 0:
        problems.append(f"run {resumes + 1} exited {process.returncode}: {err.strip()}")
        return kills, problems, finished_in
    got = results_of(job, out)
    if sorted(got) != sorted(reference):
        problems.append(f"result files differ: {sorted(got)} vs {sorted(reference)}")
    for name in reference:
        if name in got:
            changed = differences(reference[name], got[name])
            if changed:
                problems.append(f"{name}: differs from the uninterrupted run in {', '.join(changed[:5])}")
    return kills, problems, finished_in


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cardiobo", default=str(ROOT / "build" / "bin" / "cardiobo"))
    parser.add_argument("--jobs", default="train,estimate,experiment,experiment-moved")
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--seed", type=int, default=1, help="of the kill moments")
    parser.add_argument("--work", help="folder for inputs and runs (default: a temporary one, removed)")
    args = parser.parse_args()
    work = Path(args.work) if args.work else Path(tempfile.mkdtemp(prefix="cardiobo_kill_"))
    # A copy, so that a rebuild of the tree's binary during the trials changes nothing.
    work.mkdir(parents=True, exist_ok=True)
    cardiobo = str(work / "cardiobo")
    shutil.copy2(args.cardiobo, cardiobo)
    rng = random.Random(args.seed)
    os.environ.setdefault("OMPI_MCA_ess_singleton_isolated", "1")
    try:
        make_inputs(cardiobo, work / "inputs")
        all_jobs = jobs(work / "inputs")
        failures = 0
        print(f"{'job':<16} {'trials':>6} {'kills':>6} {'identical':>9} {'damaged':>7} {'T (s)':>7}", flush=True)
        for name in args.jobs.split(","):
            job = all_jobs[name]
            reference_out = work / name / "reference"
            shutil.rmtree(work / name, ignore_errors=True)
            reference_out.mkdir(parents=True)
            place_inputs(job, work / "inputs", reference_out)
            began = time.monotonic()
            run(cardiobo, job.command(reference_out), work)
            wall = time.monotonic() - began
            reference = results_of(job, reference_out)
            identical = kills = damaged_count = 0
            for t in range(args.trials):
                # A run that beat its kill (the reference ran on a busier machine) is tried again
                # with the shorter time, so that the kills land inside the runs.
                for attempt in range(3):
                    out = work / name / f"trial{t:02d}-{attempt}"
                    k, problems, finished_in = trial(cardiobo, job, work / "inputs", out, reference, wall, rng, t % 3 == 2)
                    if finished_in is None or problems:
                        break
                    print(f"  {name} trial {t}: ended in {finished_in:.2f} s, before its kill", file=sys.stderr)
                    wall = min(wall, finished_in)
                    for folder in out.parent.glob(f"{out.name}*"):
                        shutil.rmtree(folder, ignore_errors=True)
                kills += k
                damaged_count += sum("damaged" in p for p in problems)
                if problems:
                    failures += 1
                    for p in problems:
                        print(f"  {name} trial {t}: {p}", file=sys.stderr)
                else:
                    identical += 1
            print(f"{name:<16} {args.trials:>6} {kills:>6} {identical:>9} {damaged_count:>7} {wall:>7.1f}", flush=True)
        return 1 if failures else 0
    finally:
        if not args.work:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
