#!/usr/bin/python3
"""Writes one self-contained HTML page about an estimate or a study: open it in any browser, mail it.

For an estimate file (cardiobo estimate): the run's inputs, settings, result and timings; the
measured ECG against the ECG of the estimated θ (simulated here with the estimate's own forward
config, `cardiobo simulate --theta est.h5`), with the misfit of that fit beside the one the
estimate recorded; θ on the heart (and the truth, for a synthetic measurement); P(infarct) when
the estimate has it; the BO trace and, for d = 2 with the VAE at hand, the latent search.

For a study folder (cardiobo experiment -o DIR): summary.md (the tables and paired tests) and the
figures of tools/plot_study.py (metrics per method, θ per case).

The figures are drawn by the plotting tools beside this script (plot_ecg.py, plot_field.py,
plot_bo.py, plot_study.py) and embedded as PNG; nothing else is needed to view the page.
Paths recorded in the estimate (heart, measurement, VAE) are tried as given, then against the
estimate's folder; --heart, --measured and --vae override them.

Usage:
  /usr/bin/python3 tools/report.py est.h5 -o est.html
  /usr/bin/python3 tools/report.py est.h5 -o est.html --heart patient2.h5 --vae vae.h5 --cardiobo build/bin/cardiobo
  /usr/bin/python3 tools/report.py study/ -o study.html

Errors are one line "report.py: FILE: problem" and exit code 1; a figure that cannot be drawn is
said so on the page and on stderr, and the rest of the page is written. The page goes to
NAME.tmp first and is renamed onto NAME.
"""

import argparse
import base64
import datetime
import glob
import html
import os
import subprocess
import sys
import tempfile

try:
    import h5py
    import numpy as np
except ImportError as error:
    print(f"report.py: {error} (run with /usr/bin/python3, which has h5py and numpy)", file=sys.stderr)
    sys.exit(1)

from cardiobo_files import PlotError, open_cardiobo, text  # noqa: E402  (beside this script)

PROG = "report.py"
HERE = os.path.dirname(os.path.abspath(__file__))
ESTIMATE_SCHEMA = "cardiobo.estimate"
MEASUREMENT_SCHEMA = "cardiobo.ecg"
STYLE = """
body { font-family: sans-serif; max-width: 1100px; margin: 2em auto; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 2em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.5em 0; } td, th { padding: 2px 10px; text-align: left;
vertical-align: top; border-bottom: 1px solid #eee; } th { background: #f4f4f4; }
img { max-width: 100%; } .missing { color: #a00; } pre { background: #f8f8f8; padding: 0.5em; }
"""


def progress(message):
    print(f"{PROG}: {message}", file=sys.stderr, flush=True)


class Page:
    """The HTML of the page, section by section."""

    def __init__(self, title):
        self.title = title
        self.parts = []

    def heading(self, words):
        self.parts.append(f"<h2>{html.escape(words)}</h2>")

    def paragraph(self, words):
        self.parts.append(f"<p>{html.escape(words)}</p>")

    def table(self, rows, header=None):
        out = ["<table>"]
        if header:
            out.append("<tr>" + "".join(f"<th>{html.escape(str(h))}</th>" for h in header) + "</tr>")
        for row in rows:
            out.append("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>")
        out.append("</table>")
        self.parts.append("\n".join(out))

    def figure(self, png, caption):
        if png is None or not os.path.exists(png):
            self.parts.append(f'<p class="missing">{html.escape(caption)}: not drawn (see stderr)</p>')
            return
        with open(png, "rb") as f:
            data = base64.b64encode(f.read()).decode()
        self.parts.append(f'<figure><img alt="{html.escape(caption)}" src="data:image/png;base64,{data}">'
                          f"<figcaption>{html.escape(caption)}</figcaption></figure>")

    def raw(self, markup):
        self.parts.append(markup)

    def write(self, output):
        generated = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
        document = ("<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\">"
                    f"<title>{html.escape(self.title)}</title><style>{STYLE}</style></head><body>"
                    f"<h1>{html.escape(self.title)}</h1><p>Written by tools/report.py, {generated}.</p>"
                    + "\n".join(self.parts) + "</body></html>\n")
        folder = os.path.dirname(os.path.abspath(output))
        if not os.path.isdir(folder):
            raise PlotError(output, f"folder {os.path.dirname(output) or '.'} does not exist")
        temporary = output + ".tmp"
        with open(temporary, "w", encoding="utf-8") as f:
            f.write(document)
        os.replace(temporary, output)


def run_tool(arguments, what):
    """Runs a command; True when it succeeded, else says why on stderr."""
    result = subprocess.run(arguments, capture_output=True, text=True)
    if result.returncode != 0:
        last = (result.stderr.strip() or result.stdout.strip()).splitlines()
        progress(f"{what}: {last[-1] if last else 'failed'}")
        return False
    return True


def plot(tool, arguments, output, what):
    return output if run_tool([sys.executable, os.path.join(HERE, tool)] + arguments + ["-o", output], what) else None


def locate(recorded, estimate_path, override, what):
    """The file recorded in the estimate, as given or next to the estimate; None when absent."""
    if override:
        if not os.path.exists(override):
            raise PlotError(override, f"no such file ({what})")
        return override
    for candidate in (recorded, os.path.join(os.path.dirname(os.path.abspath(estimate_path)), recorded),
                      os.path.join(os.path.dirname(os.path.abspath(estimate_path)), os.path.basename(recorded))):
        if recorded and os.path.exists(candidate):
            return candidate
    progress(f"{what} {recorded!r} (recorded in the estimate) not found; give --{what}")
    return None


def attributes(group):
    return {key: (text(value) if isinstance(value, (bytes, str)) else value) for key, value in group.attrs.items()}


def number(value, digits=4):
    if isinstance(value, (float, np.floating)):
        return f"{value:.{digits}g}"
    return str(value)


def fit_misfit(fit_path, measured_path):
    """‖Y − Ŷ‖² over the measurement's leads, the model re-referenced to their average as
    `estimate` does (docs/ecg-import.md)."""
    with h5py.File(measured_path, "r") as m, h5py.File(fit_path, "r") as s:
        measured = m["ecg"][()]
        names = list(m["electrode_names"].asstr()[()])
        electrodes = list(s["ecg/electrode_names"].asstr()[()])
        fitted = s["fields/0/ecg"][()].astype(float)
    columns = [electrodes.index(name) for name in names]
    model = fitted[:, columns]
    if len(columns) != len(electrodes):
        model = model - model.mean(axis=1, keepdims=True)
    return float(((measured - model) ** 2).sum()), float((measured ** 2).sum())


def estimate_report(args, work):
    f, _ = open_cardiobo(args.input, (ESTIMATE_SCHEMA,))
    with f:
        meta, options, inputs = attributes(f["meta"]), attributes(f["options"]), attributes(f["inputs"])
        metrics = attributes(f["metrics"]) if "metrics" in f else {}
        best = attributes(f["best"])
        has_truth = "truth" in f and "theta" in f["truth"]
        has_probability = "uncertainty" in f
        d = int(inputs.get("latent_dimension", 0))
        forward_config = text(inputs.get("forward_config", meta.get("config", "")))
    page = Page(f"cardiobo estimate: {os.path.basename(args.input)}")
    heart = locate(inputs.get("heart_file", ""), args.input, args.heart, "heart")
    measured = locate(inputs.get("ecg_file", ""), args.input, args.measured, "measured")
    vae = locate(inputs.get("vae_file", ""), args.input, args.vae, "vae") if d == 2 else args.vae

    page.heading("Result")
    rows = [("evaluations", metrics.get("evaluations", "")), ("iterations", metrics.get("iterations", "")),
            ("best misfit −‖Y − Y(z)‖²", number(best.get("value"))),
            ("found at evaluation", best.get("evaluation", "")),
            ("infarct (Otsu)", f"{100 * float(best.get('infarct_fraction', 0)):.1f}% of nodes "
                               f"(threshold θ = {number(best.get('otsu_threshold'), 3)})")]
    if "dice" in metrics:
        rows += [("Dice against the truth", number(metrics["dice"], 3)), ("RMSE of θ", number(metrics["rmse"], 3)),
                 ("truth's infarct", f"{100 * float(metrics['truth_infarct_fraction']):.1f}% of nodes")]
    page.table(rows)

    page.heading("Measured and fitted ECG")
    fit_png = None
    if heart and measured and not args.no_fit:
        config = os.path.join(work, "forward.yaml")
        with open(config, "w") as out:
            out.write(forward_config)
        fit = os.path.join(work, "fit.h5")
        progress("simulating the estimated θ for the fitted ECG")
        if run_tool([args.cardiobo, "simulate", "-q", heart, "--theta", args.input, "-c", config, "-o", fit],
                    "cardiobo simulate --theta"):
            with h5py.File(measured, "r") as m:
                twelve = "ecg12" in m
            leads = ["--leads", "12"] if twelve else ["--leads", "120"]
            fit_png = plot("plot_ecg.py", [fit, "--measured", measured, "--label", "fitted"] + leads,
                           os.path.join(work, "ecg.png"), "plot_ecg.py")
            misfit, energy = fit_misfit(fit, measured)
            page.paragraph(f"The fit, simulated again: ‖Y − Ŷ‖² = {misfit:.9g} ({100 * np.sqrt(misfit / energy):.2f}% "
                           f"of ‖Y‖); the estimate recorded {-float(best.get('value')):.9g}.")
    elif args.no_fit:
        page.paragraph("Not simulated (--no-fit).")
    page.figure(fit_png, "measured (black) and the estimate's ECG")

    page.heading("θ on the heart")
    page.figure(plot("plot_field.py", [args.input, "--quantity", "theta"], os.path.join(work, "theta.png"),
                     "plot_field.py theta"), "estimated θ (best evaluation)")
    if has_truth:
        page.figure(plot("plot_field.py", [args.input, "--quantity", "theta_truth"],
                         os.path.join(work, "truth.png"), "plot_field.py theta_truth"), "the truth's θ")
    if has_probability:
        page.figure(plot("plot_field.py", [args.input, "--quantity", "infarct_probability"],
                         os.path.join(work, "p.png"), "plot_field.py infarct_probability"),
                    "P(infarct) per node, from the posterior over z")

    page.heading("Bayesian optimisation")
    bo = [args.input]
    search = os.path.join(work, "search.png")
    if d == 2 and vae:
        bo += ["--vae", vae, "--search", search]
    page.figure(plot("plot_bo.py", bo, os.path.join(work, "bo.png"), "plot_bo.py"), "best misfit by evaluation")
    if d == 2 and vae:
        page.figure(search if os.path.exists(search) else None, "the latent search over the prior and the GP mean")

    page.heading("Settings")
    page.table(sorted(options.items()), header=("option", "value"))
    page.table([(k, v) for k, v in sorted(inputs.items()) if k != "forward_config"], header=("input", "value"))
    page.heading("Times")
    page.table([(k.replace("seconds_", ""), f"{float(v):.2f} s") for k, v in sorted(metrics.items())
                if k.startswith("seconds_")], header=("stage", "wall time"))
    page.heading("Provenance")
    page.table([(k, v) for k, v in sorted(meta.items()) if k != "config"])
    page.raw("<details><summary>forward-model config</summary><pre>" + html.escape(forward_config) + "</pre></details>")
    return page


def markdown(lines):
    """summary.md as HTML: headings, pipe tables and paragraphs (what `experiment` writes)."""
    out, table = [], []

    def flush_table():
        if table:
            rows = [[c.strip() for c in line.strip().strip("|").split("|")] for line in table
                    if not set(line.replace("|", "").strip()) <= set("-: ")]
            out.append("<table>" + "".join(
                "<tr>" + "".join(f"<{'th' if i == 0 else 'td'}>{html.escape(c)}</{'th' if i == 0 else 'td'}>"
                                 for c in row) + "</tr>" for i, row in enumerate(rows)) + "</table>")
            table.clear()

    for line in lines:
        if line.startswith("|"):
            table.append(line)
            continue
        flush_table()
        if line.startswith("#"):
            level = min(len(line) - len(line.lstrip("#")) + 1, 4)
            out.append(f"<h{level}>{html.escape(line.lstrip('#').strip())}</h{level}>")
        elif line.strip():
            out.append(f"<p>{html.escape(line)}</p>")
    flush_table()
    return "\n".join(out)


def study_report(args, work):
    summary = os.path.join(args.input, "summary.md")
    if not os.path.exists(summary):
        raise PlotError(args.input, "no summary.md: not the output folder of `cardiobo experiment`")
    page = Page(f"cardiobo study: {os.path.basename(os.path.abspath(args.input))}")
    with open(summary, encoding="utf-8") as f:
        page.raw(markdown(f.read().splitlines()))
    page.heading("Figures")
    if run_tool([sys.executable, os.path.join(HERE, "plot_study.py"), args.input, "--output-dir", work],
                "plot_study.py"):
        for png in sorted(glob.glob(os.path.join(work, "*.png"))):
            page.figure(png, os.path.splitext(os.path.basename(png))[0])
    else:
        page.figure(None, "plot_study.py figures")
    return page


def main(argv=None):
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter,
                                     epilog="\n\n".join(__doc__.split("\n\n")[1:]))
    parser.add_argument("input", metavar="EST.h5|STUDY_DIR")
    parser.add_argument("-o", "--output", required=True, metavar="PAGE.html")
    parser.add_argument("--heart", help="prepared heart file (default: the one the estimate recorded)")
    parser.add_argument("--measured", help="measurement file (default: the one the estimate recorded)")
    parser.add_argument("--vae", help="VAE file, for the latent search of a d = 2 estimate")
    built = os.path.join(HERE, "..", "build", "bin", "cardiobo")
    parser.add_argument("--cardiobo", default=built if os.path.exists(built) else "cardiobo",
                        help="the cardiobo executable that simulates the fit (default: this repository's "
                             "build/bin/cardiobo, else cardiobo on the PATH)")
    parser.add_argument("--no-fit", action="store_true", help="leave out the fitted ECG (no simulation)")
    args = parser.parse_args(argv)
    try:
        with tempfile.TemporaryDirectory(prefix="cardiobo_report_") as work:
            page = study_report(args, work) if os.path.isdir(args.input) else estimate_report(args, work)
            page.write(args.output)
    except PlotError as error:
        print(f"{PROG}: {error}", file=sys.stderr)
        return 1
    progress(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
