import sys, math
from collections import defaultdict, Counter
exec(open('/tmp/frc/geom.py').read())
G2 = '../shared/data/cmc/CMC2/gt_world.txt'
def owners(trf):
    gt = defaultdict(dict); tr = defaultdict(dict)
    for l in open(G2):
        f = l.split()
        if len(f) >= 13: gt[int(f[0])][int(f[1])] = (float(f[7]), float(f[8]))
    for l in open(trf):
        f = l.strip().split(',')
        if f[0] != 'frame': tr[int(f[0])][int(f[1])] = (float(f[2]), float(f[3]))
    own = {}; last = {}
    for fr in range(1, 262):
        G, T = gt.get(fr, {}), tr.get(fr, {})
        pairs = sorted((math.dist(G[g], T[t]), g, t) for g in G for t in T)
        mg, mt = {}, {}
        for d, g, t in pairs:
            if d < 1 and last.get(g) == t and g not in mg and t not in mt: mg[g] = t; mt[t] = g
        for d, g, t in pairs:
            if d < 1 and g not in mg and t not in mt: mg[g] = t; mt[t] = g
        last.update(mg); own[fr] = mt
    return own
def load_dump(fn):
    out = defaultdict(list)
    for l in open(fn):
        r = l.split()
        if r[0] not in 'MU': continue
        L, T, w, h, s = map(float, r[4:9])
        out[(int(r[1]), int(r[2]))].append((r[0], int(r[3]), [L, T, L+w, T+h], s, int(r[9]) if len(r) > 9 else 0))
    return out
ref = load_dump('/tmp/frc/dump_fair_ref.txt'); refown = owners('/tmp/frc/fair_ref.csv')
dump, trf = sys.argv[1], sys.argv[2]
D = load_dump(dump); own = owners(trf)
stat = Counter(); cam = Counter(); fb = Counter(); disagree = 0; tf = 0
per_track = defaultdict(lambda: defaultdict(set))
wrong_list = []
for (fr, c), rows in sorted(D.items()):
    R = [(b, refown[fr].get(t)) for k, t, b, s, _ in ref.get((fr, c), []) if k == 'M']
    for k, t, b, s, sj in rows:
        best = max(R, key=lambda x: iou(b, x[0]), default=None)
        lab = best[1] if best and iou(b, best[0]) > 0.5 else None
        if k == 'U':
            stat['unmatched_' + ('person' if lab else 'extra')] += 1; continue
        o = own.get(fr - 1, {}).get(t) or own.get(fr, {}).get(t)
        if o is None: stat['match_track_unowned'] += 1; continue
        if lab is None: cls = 'extra'
        elif lab == o: cls = 'ok'
        else: cls = 'wrong_person'
        stat['match_' + cls] += 1
        if cls != 'ok':
            cam[(c, cls)] += 1; fb[(fr // 20 * 20, cls)] += 1
        if lab: per_track[(fr, t)][c] = lab
for key, v in per_track.items():
    if len(v) > 1:
        tf += 1
        if len(set(v.values())) > 1: disagree += 1
print(dict(sorted(stat.items())))
print('by camera', dict(sorted(cam.items())))
print('by 20-frame bin', dict(sorted(fb.items())))
print('track-frames with >=2 labelled matches: %d, of which cameras disagree on the person: %d' % (tf, disagree))
