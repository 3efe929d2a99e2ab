import os
MUT = os.environ.get('MUT', '/tmp/mut')
# Per-file table from the sample runs (s1, s2, s3: before; a later tag replaces an
# earlier one for the same mutant) and the after runs (a).
import json, glob, os, collections
# LIST: the --list output the sample was drawn from (stop 25: list_full.txt, taken
# in a tree where expand_internal.py had shown cargo-mutants the internal! modules).
lst = [l.rstrip('\n') for l in open(os.environ.get('LIST', MUT + '/list.txt'))]
count = collections.Counter(l.split(':', 1)[0] for l in lst)
short = {'CaughtMutant': 'c', 'MissedMutant': 'm', 'Unviable': 'u', 'Timeout': 't'}
def outcomes(prefix):
    res = {}
    for d in sorted(glob.glob(f'{MUT}/out/{prefix}-*/mutants.out/outcomes.json')):
        for o in json.load(open(d))['outcomes']:
            sc = o['scenario']
            if not isinstance(sc, dict) or 'Mutant' not in sc: continue
            res[sc['Mutant']['name']] = short.get(o['summary'], o['summary'])
    return res
before = {}
for p in os.environ.get('BEFORE', 's1 s2 s3').split(): before.update(outcomes(p))
after = outcomes('a')
files = collections.OrderedDict()
for name, r in before.items():
    files.setdefault(name.split(':', 1)[0], []).append(name)
def tally(names, res):
    t = collections.Counter(res[n] for n in names if n in res)
    return '/'.join(str(t[k]) for k in 'cmut')
tot_b = collections.Counter(); tot_a = collections.Counter()
rows = []
for f, names in files.items():
    b = tally(names, before)
    # after: the before outcome, replaced where the mutant was re-run
    merged = {n: after.get(n, before[n]) for n in names}
    a = tally(names, merged)
    tot_b.update(before[n] for n in names); tot_a.update(merged.values())
    missed = [n.split(': ', 1)[1] + ' (' + n.split(':')[1] + ')' for n in names if before[n] == 'm']
    rows.append(f"| `{f[4:]}` | {count[f]} | {len(names)} | {b} | {a if a != b else '='} | {'; '.join(missed)} |")
print('\n'.join(rows))
print(f"| **all sampled** | {sum(count[f] for f in files)} | {sum(len(v) for v in files.values())} | "
      f"{'/'.join(str(tot_b[k]) for k in 'cmut')} | {'/'.join(str(tot_a[k]) for k in 'cmut')} | |")
print()
print('after-only:', {k: v for k, v in after.items() if k not in before})
sampled = set(files)
rest = [l.split('\t') for l in open(os.environ.get('SAMPLE', MUT + '/sample1.tsv'))]
left = [(f, n) for f, n, *_ in rest if f not in sampled]
print('NOT REACHED', len(left), sum(int(n) for _, n in left))
print(', '.join(f"`{f[4:]}` ({n})" for f, n in left))
