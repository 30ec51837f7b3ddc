#!/usr/bin/env python3
"""Controlled priming figures of issue 21 through the CLI (docs/rmdn.md, "Priming by a style code").

The bed: the 52 letters of data/reference/handwriting (jules and max) reconstructed with
`ductus reconstruct`; for the VTP, their targets sheared by +0.6 and by -0.6 (x += s*y), one folder
per shear; for the DPP, two dynamic styles over the same targets, dt ~ N(0.5, 0.05), theta ~
N(+0.4, 0.08) and dt ~ N(0.9, 0.05), theta ~ N(-0.2, 0.08).

VTP: for each training seed, `train vtp` on both shear folders with the documented options, then
`generate --prime-vtp` with three letters of one shear (16 generation seeds per sign by default,
60 targets); the slant Sxy/Syy of the generated targets' pen-down steps against the style's own.
Acceptance: >= 60 % of the slant kept on average and the right sign in >= 90 % of the seeds, for
both signs.

DPP (--dpp-check): `train dpp` on letters A-M of both writers in both dynamic styles, then
`stylise` of 7 unseen letters (N-Z, the other writer) primed with 7 A-M examples x 2 writers per
style; an output is attributed to the style whose (mean dt, mean theta) is nearest. Acceptance:
>= 95 % attributed to the primed style, for both styles.

Python 3 standard library only. Exit status 1 when a figure misses its acceptance.

  scripts/eval_priming.py                      # training seeds 1-5, 300 epochs, two trainings at a time
  scripts/eval_priming.py --seeds 2 --epochs 60 --dpp-check
"""
import argparse
import concurrent.futures
import glob
import json
import math
import os
import random
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LETTERS = 'ABCDEFGHIJKLMNOPQRSTUVWXYZ'
WRITERS = ('jules', 'max')
SHEARS = (('shear_pos', 0.6), ('shear_neg', -0.6))
DYNAMICS = (('dyn_a', 0.5, 0.4), ('dyn_b', 0.9, -0.2))
VTP_OPTIONS = ['--augment', '4', '--hidden', '48', '--mixtures', '12', '--seq', '48', '--batch', '16', '--epochs', '300',
               '--patience', '300', '--keep', '1', '--lr', '3e-3', '--chain', '4']
DPP_OPTIONS = ['--augment', '4', '--hidden', '64', '--mixtures', '5', '--epochs', '30', '--seq', '64']


def run(args):
    return subprocess.run(args, check=True, capture_output=True, text=True)


def points(plan):
    """(dv, pen_up) of a plan's targets in units of its bounding-box diagonal (as vtp_points)."""
    allv = [v for g in plan['gestures'] for v in g['targets']]
    xs, ys = [v[0] for v in allv], [v[1] for v in allv]
    diag = math.hypot(max(xs) - min(xs), max(ys) - min(ys)) or 1.0
    out, prev = [], None
    for g in plan['gestures']:
        for i, v in enumerate(g['targets']):
            out.append(((0.0, 0.0) if prev is None else ((v[0] - prev[0]) / diag, (v[1] - prev[1]) / diag), i == 0))
            prev = v
    return out


def slant(pts):
    """Sxy / Syy of the pen-down steps (a shear x += s*y adds s to it)."""
    sxy = sum(d[0] * d[1] for d, up in pts[1:] if not up)
    syy = sum(d[1] * d[1] for d, up in pts[1:] if not up)
    return sxy / syy if syy > 0 else 0.0


def load(path):
    with open(path, encoding='utf-8') as f:
        return json.load(f)


def save(doc, path):
    with open(path, 'w', encoding='utf-8') as f:
        json.dump(doc, f)


def make_bed(ductus, data, work):
    """Reconstructed letters (plans/WRITER/L.json) and the styled copies (STYLE/WRITER_L.json)."""
    for w in WRITERS:
        os.makedirs(f'{work}/plans/{w}', exist_ok=True)
        for gml in sorted(glob.glob(f'{data}/{w}/*.gml')):
            out = f'{work}/plans/{w}/{os.path.splitext(os.path.basename(gml))[0]}.json'
            if not os.path.exists(out):
                run([ductus, 'reconstruct', gml, '-o', out])
    for name, s in SHEARS:
        os.makedirs(f'{work}/{name}', exist_ok=True)
        for w in WRITERS:
            for f in sorted(glob.glob(f'{work}/plans/{w}/*.json')):
                p = load(f)
                for g in p['gestures']:
                    g['targets'] = [[x + s * y, y] for x, y in g['targets']]
                save(p, f'{work}/{name}/{w}_{os.path.basename(f)}')
    rng = random.Random(5)
    for name, dt, th in DYNAMICS:
        os.makedirs(f'{work}/{name}', exist_ok=True)
        for w in WRITERS:
            for f in sorted(glob.glob(f'{work}/plans/{w}/*.json')):
                p = load(f)
                for g in p['gestures']:
                    for st in g['strokes']:
                        st['dt'] = min(1.5, max(0.05, rng.gauss(dt, 0.05)))
                        st['theta'] = rng.gauss(th, 0.08)
                save(p, f'{work}/{name}/{w}_{os.path.basename(f)}')


def train_dpp(ductus, work, seed):
    out = f'{work}/dyn{seed}.dpp'
    files = [f'{work}/{name}/{w}_{L}.json' for name, _, _ in DYNAMICS for w in WRITERS for L in LETTERS[:13]]
    summary = json.loads(run([ductus, 'train', 'dpp', *files, '-o', out, *DPP_OPTIONS, '--seed', str(seed), '--json', '-q']).stdout)
    return out, summary


def eval_dpp(ductus, work, dpp):
    """Share of stylised unseen letters attributed to the primed dynamic style, per style."""
    means = {name: (dt, th) for name, dt, th in DYNAMICS}
    result = {}
    for name, _, _ in DYNAMICS:
        hits = n = 0
        for k, primed in enumerate('ACEGIKM'):
            for w in WRITERS:
                other = WRITERS[1 - WRITERS.index(w)]
                for L in 'NPRTVXZ':
                    out = f'{work}/stylised.json'
                    run([ductus, 'stylise', f'{work}/plans/{other}/{L}.json', '--model', dpp, '--prime', f'{work}/{name}/{w}_{primed}.json',
                         '--seed', str(k + 1), '-o', out])
                    p = load(out)
                    dts = [s['dt'] for g in p['gestures'] for i, s in enumerate(g['strokes']) if i > 0]
                    ths = [s['theta'] for g in p['gestures'] for s in g['strokes']]
                    dt, th = sum(dts) / len(dts), sum(ths) / len(ths)
                    hits += min(means, key=lambda m: math.hypot(dt - means[m][0], th - means[m][1])) == name
                    n += 1
        result[name] = (hits, n)
    return result


def train_vtp(ductus, work, seed, epochs):
    out = f'{work}/shear{seed}.vtp'
    files = [f for name, _ in SHEARS for f in sorted(glob.glob(f'{work}/{name}/*.json'))]
    options = list(VTP_OPTIONS)
    options[options.index('--epochs') + 1] = str(epochs)
    summary = json.loads(run([ductus, 'train', 'vtp', *files, '-o', out, *options, '--seed', str(seed), '--json', '-q']).stdout)
    return out, summary


def eval_vtp(ductus, work, vtp, dpp, samples):
    """Per shear: (style slant, generated slants) with three primes of that shear, one seed each."""
    result = {}
    for name, _ in SHEARS:
        style = slant([q for f in sorted(glob.glob(f'{work}/{name}/*.json')) for q in points(load(f))])
        slants = []
        for k in range(samples):
            w = WRITERS[k % 2]
            primes = [f'{work}/{name}/{w}_{LETTERS[(3 * k + i) % 26]}.json' for i in range(3)]
            out = f'{os.path.splitext(vtp)[0]}_{name}_{k}.json'
            run([ductus, 'generate', '--vtp', vtp, '--dpp', dpp, '--prime-vtp', *primes, '--targets', '60', '--seed', str(k + 1), '-o', out])
            slants.append(slant(points(load(out))))
        result[name] = (style, slants)
    return result


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--ductus', default=f'{ROOT}/build/tools/ductus', help='the ductus binary (default: build/tools/ductus)')
    ap.add_argument('--data', default=f'{ROOT}/data/reference/handwriting', help='folder with jules/ and max/ letters (GML)')
    ap.add_argument('--work', help='folder for the bed, models and samples (default: a new temporary folder)')
    ap.add_argument('--seeds', default='1,2,3,4,5', help='VTP training seeds, comma-separated (default 1,2,3,4,5)')
    ap.add_argument('--epochs', type=int, default=300, help='VTP training epochs (default 300, the acceptance)')
    ap.add_argument('--samples', type=int, default=16, help='generation seeds per sign (default 16)')
    ap.add_argument('--jobs', type=int, default=2, help='trainings run at a time (default 2)')
    ap.add_argument('--dpp-check', action='store_true', help='also the DPP priming figure on the dynamic-style bed')
    a = ap.parse_args()
    work = a.work or tempfile.mkdtemp(prefix='ductus-priming-')
    os.makedirs(work, exist_ok=True)
    print(f'bed and models in {work}', flush=True)
    make_bed(a.ductus, a.data, work)
    ok = True
    dpp, _ = train_dpp(a.ductus, work, 1)  # the VTP figures depend on the targets only; any DPP will do
    if a.dpp_check:
        for name, (hits, n) in eval_dpp(a.ductus, work, dpp).items():
            passed = hits >= 0.95 * n
            ok &= passed
            print(f'DPP {name}: {hits} of {n} attributed to the primed style ({100 * hits / n:.0f} %) {"pass" if passed else "FAIL"}', flush=True)
    seeds = [int(s) for s in a.seeds.split(',') if s]
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, a.jobs)) as pool:
        trained = list(pool.map(lambda s: train_vtp(a.ductus, work, s, a.epochs), seeds))
    print('| training seed | + style: mean slant (kept) | right sign | − style: mean slant (kept) | right sign | best val. NLL | training |')
    print('|---|---|---|---|---|---|---|')
    for seed, (vtp, summary) in zip(seeds, trained):
        cells = []
        figures = eval_vtp(a.ductus, work, vtp, dpp, a.samples)
        for name, _ in SHEARS:
            style, slants = figures[name]
            mean = sum(slants) / len(slants)
            right = sum(1 for s in slants if s * style > 0)
            kept = mean / style
            ok &= kept >= 0.6 and right >= 0.9 * len(slants)
            cells.append(f'{mean:+.3f} ({100 * kept:.0f} %) | {right} of {len(slants)}')
        print(f'| {seed} | {" | ".join(cells)} | {summary["best_validation_nll"]:.3f} | {summary["seconds"]:.0f} s |', flush=True)
    print('acceptance: ' + ('pass' if ok else 'FAIL (>= 60 % kept and >= 90 % right sign for both shears; DPP >= 95 %)'))
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
