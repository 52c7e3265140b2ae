import json, sys, math
from collections import defaultdict
seq, det = sys.argv[1], sys.argv[2]
minsc = float(sys.argv[3]) if len(sys.argv) > 3 else 0.5
AREA = len(sys.argv) > 4
scores = defaultdict(list)
base = f'../shared/data/cmc/{seq}'
cams = json.load(open(f'{base}/cameras.json'))['cameras']
gt = defaultdict(list)
for l in open(f'{base}/gt_world.txt'):
    f = l.split()
    if len(f) < 13: continue
    gt[int(f[0])].append((int(f[1]), *map(float, f[7:13])))
def proj(P, X):
    u = [sum(P[r][k]*X[k] for k in range(3)) + P[r][3] for r in range(3)]
    return (u[0]/u[2], u[1]/u[2], u[2])
def gtbox(P, g):
    _, x, y, z, hx, hy, hz = g
    pts = [proj(P, (x+s*hx*(a==0), y+s*hy*(a==1), z+s*hz*(a==2))) for a in range(3) for s in (-1, 1)]
    us = [p[0] for p in pts]; vs = [p[1] for p in pts]
    d = proj(P, (x, y, z))[2]
    return [min(us), min(vs), max(us), max(vs)], d
def iou(a, b):
    iw = min(a[2], b[2]) - max(a[0], b[0]); ih = min(a[3], b[3]) - max(a[1], b[1])
    if iw <= 0 or ih <= 0: return 0
    i = iw*ih
    return i / ((a[2]-a[0])*(a[3]-a[1]) + (b[2]-b[0])*(b[3]-b[1]) - i)
def cov(a, b):  # share of a inside b
    iw = min(a[2], b[2]) - max(a[0], b[0]); ih = min(a[3], b[3]) - max(a[1], b[1])
    if iw <= 0 or ih <= 0: return 0
    return iw*ih/((a[2]-a[0])*(a[3]-a[1]))
tot = defaultdict(int); errs = defaultdict(list)
for ci, cam in enumerate(cams):
    P = cam['P']; W, H = cam['width'], cam['height']
    dets = defaultdict(list)
    for l in open(f'{base}/{det}/Cam_{ci+1}.txt'):
        f = l.split(',')
        if len(f) < 7: continue
        L, T, w, h, s = map(float, f[2:7])
        if s >= minsc:
            u, v = L + w/2, T + h
            A = [[P[0][0], P[0][1], P[0][3]], [P[1][0], P[1][1], P[1][3]], [P[2][0], P[2][1], P[2][3]]]
            # solve A [x y 1]^T ~ [u v 1]
            a = [[A[0][0]-u*A[2][0], A[0][1]-u*A[2][1]], [A[1][0]-v*A[2][0], A[1][1]-v*A[2][1]]]
            r = [u*A[2][2]-A[0][2], v*A[2][2]-A[1][2]]
            dt = a[0][0]*a[1][1]-a[0][1]*a[1][0]
            x = (r[0]*a[1][1]-a[0][1]*r[1])/dt; y = (a[0][0]*r[1]-a[1][0]*r[0])/dt
            if AREA and not (2.03 <= x <= 6.3 and 0 <= y <= 3.41): continue
            dets[int(f[0])].append(([L, T, L+w, T+h], s))
    c = defaultdict(int)
    for fr in range(1, 262):
        G = []
        for g in gt.get(fr, []):
            b, d = gtbox(P, g)
            if d <= 0: continue
            vis = [max(b[0], 0), max(b[1], 0), min(b[2], W), min(b[3], H)]
            if vis[2] <= vis[0] or vis[3] <= vis[1]: continue
            G.append((g[0], b, vis, d))
        # occlusion of each GT by nearer GT
        occ = {}
        for gid, b, vis, d in G:
            occ[gid] = max([cov(b, b2) for g2, b2, v2, d2 in G if d2 < d] + [0])
        D = dets.get(fr, [])
        pairs = sorted(((iou(vis, db), i, j) for i, (gid, b, vis, d) in enumerate(G) for j, (db, s) in enumerate(D)), reverse=True)
        mg, md = {}, {}
        for v, i, j in pairs:
            if v < 0.4: break
            if i in mg or j in md: continue
            mg[i] = j; md[j] = i
        for i, (gid, b, vis, d) in enumerate(G):
            cut = b[3] > H + 1 or b[0] < -1 or b[2] > W + 1
            c['gt_visible'] += 1
            if occ[gid] > 0.5: c['gt_occluded>50%'] += 1
            if cut: c['gt_cut_by_edge'] += 1
            if i in mg:
                c['gt_detected'] += 1
                db = D[mg[i]][0]; h = vis[3]-vis[1]; scores['tp'].append(D[mg[i]][1])
                e_bot = (db[3]-vis[3])/h
                errs['left'].append((db[0]-vis[0])/h); errs['top'].append((db[1]-vis[1])/h)
                errs['lnw'].append(math.log((db[2]-db[0])/(vis[2]-vis[0]))); errs['lnh'].append(math.log((db[3]-db[1])/h))
                if e_bot < -0.15: c['det_bottom_short>15%'] += 1
                if occ[gid] > 0.3: c['det_of_occluded'] += 1
            else:
                c['gt_missed'] += 1
                if occ[gid] > 0.5: c['gt_missed_occluded'] += 1
        for j, (db, s) in enumerate(D):
            if j in md: continue
            best = max([cov(db, vis) for gid, b, vis, d in G] + [0])
            bi = max([iou(db, vis) for gid, b, vis, d in G] + [0])
            cls = 'dup' if best > 0.7 else ('ovl' if bi > 0.2 else 'bg')
            scores[cls].append(D[j][1])
            if best > 0.7: c['extra_inside_a_person(partial/dup)'] += 1
            elif bi > 0.2: c['extra_overlapping_person'] += 1
            else: c['extra_background'] += 1
    print(seq, det, cam['name'], dict(c))
    for k, v in c.items(): tot[k] += v
print('TOTAL', dict(tot))
def q(v, p): v = sorted(v); return v[int(p*(len(v)-1))]
for k, v in errs.items():
    m = sorted(v)[len(v)//2]; mad = q([abs(x-m) for x in v], 0.5)*1.4826
    print('err', k, 'median %.3f robust-std %.3f p05 %.3f p95 %.3f' % (m, mad, q(v, .05), q(v, .95)))

for k, v in scores.items():
    bins=[0.3,0.5,0.7,0.9,0.95,0.99,1.01]
    print('scores', k, len(v), [sum(1 for x in v if bins[i]<=x<bins[i+1]) for i in range(len(bins)-1)])
