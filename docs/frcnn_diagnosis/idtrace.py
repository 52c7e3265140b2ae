import sys, math
from collections import defaultdict
gtf, trf = sys.argv[1], sys.argv[2]
gt = defaultdict(dict); tr = defaultdict(dict)
for l in open(gtf):
    f = l.split()
    if len(f) >= 13: gt[int(f[0])][int(f[1])] = (float(f[7]), float(f[8]))
for l in open(trf):
    if l.startswith('frame'): continue
    f = l.strip().split(',')
    tr[int(f[0])][int(f[1])] = (float(f[2]), float(f[3]))
last = {}; events = []; born = {}; fp = defaultdict(int)
owner = {}  # track -> gt ids seen
for fr in sorted(set(gt) | set(tr)):
    G, T = gt.get(fr, {}), tr.get(fr, {})
    for t in T:
        if t not in born: born[t] = fr
    pairs = sorted((math.dist(G[g], T[t]), g, t) for g in G for t in T)
    mg, mt = {}, {}
    # keep previous matches first (CLEAR-MOT style)
    for d, g, t in pairs:
        if d < 1 and last.get(g) == t and g not in mg and t not in mt: mg[g] = t; mt[t] = g
    for d, g, t in pairs:
        if d < 1 and g not in mg and t not in mt: mg[g] = t; mt[t] = g
    for g, t in mg.items():
        if g in last and last[g] != t:
            events.append((fr, g, last[g], t, 'new' if born[t] == fr else 'old(%d)' % born[t], G[g]))
        last[g] = t
        owner.setdefault(t, set()).add(g)
    for t in T:
        if t not in mt: fp[t] += 1
print('switch events (frame, gt, from track, to track, to-track born, gt xy):')
for e in events: print('  %3d gt%-2d %3d -> %3d %-8s (%.2f,%.2f)' % (e[0], e[1], e[2], e[3], e[4], *e[5]))
print('tracks:', len(born), 'unmatched rows per track:', {t: n for t, n in fp.items() if n > 2})
print('tracks covering >1 gt:', {t: sorted(g) for t, g in owner.items() if len(g) > 1})
