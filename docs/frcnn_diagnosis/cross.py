import sys, math, json
from collections import defaultdict, Counter
exec(open('/tmp/frc/geom.py').read())
seq = sys.argv[1]; base = f'../shared/data/cmc/{seq}'
cams = json.load(open(f'{base}/cameras.json'))['cameras']
def load(d, c, ms):
    D = defaultdict(list)
    for l in open(f'{base}/{d}/Cam_{c+1}.txt'):
        f = l.split(',')
        L, T, w, h, s = map(float, f[2:7])
        if s >= ms: D[int(f[0])].append(([L, T, L+w, T+h], s))
    return D
tot = Counter(); bot = []; edge = Counter()
for c in range(4):
    F = load('det_frcnn', c, 0.5); M = load('det_fairmot', c, 0.3)
    H = cams[c]['height']; W = cams[c]['width']
    cnt = Counter()
    for fr in F:
        ms = M.get(fr, [])
        pairs = sorted(((iou(a, b), i, j) for i, (a, _) in enumerate(F[fr]) for j, (b, _) in enumerate(ms)), reverse=True)
        mi, mj = {}, {}
        for v, i, j in pairs:
            if v < 0.5: break
            if i in mi or j in mj: continue
            mi[i] = j; mj[j] = i
        for i, (a, s) in enumerate(F[fr]):
            if a[3] >= H - 2: edge['bottom_at_image_edge'] += 1
            if a[0] <= 2 or a[2] >= W - 2: edge['side_at_image_edge'] += 1
            if i in mi:
                b = ms[mi[i]][0]; hh = b[3]-b[1]
                bot.append((a[3]-b[3])/hh); cnt['same_as_fairmot'] += 1
            else:
                inside = max([cov(a, b) for b, _ in ms] + [0])
                nest = max([cov(a, b) for k, (b, _) in enumerate(F[fr]) if k != i] + [0])
                if inside > 0.8 or nest > 0.8:
                    # inside another box: upper-body / partial box?
                    cnt['inside_other_box'] += 1
                    par = [b for b, _ in ms + F[fr] if b is not a and cov(a, b) > 0.8]
                    if par and min(par, key=lambda b: b[3]-b[1])[3] - a[3] > 0.2*(a[3]-a[1]): cnt['inside_other_box_bottom_short'] += 1
                else: cnt['no_fairmot_counterpart'] += 1
    print(seq, 'cam', c+1, dict(cnt)); tot.update(cnt)
print('total', dict(tot), dict(edge))
bot.sort(); n = len(bot)
print('bottom frcnn-fairmot /h: p05 %.3f p25 %.3f p50 %.3f p75 %.3f p95 %.3f' % tuple(bot[int(q*(n-1))] for q in (.05, .25, .5, .75, .95)))
