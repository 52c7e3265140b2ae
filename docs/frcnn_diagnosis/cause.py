import sys
exec(open('/tmp/frc/lab.py').read().split("dump, trf = sys.argv[1]")[0])
from collections import Counter, defaultdict
dump, trf = sys.argv[1], sys.argv[2]
D = load_dump(dump); own = owners(trf)
# FRCNN boxes per (frame, cam) (>=0.5, any, from the dump = in-area candidates)
def label(fr, c, b):
    R = [(rb, refown[fr].get(t)) for k, t, rb, s, _ in ref.get((fr, c), []) if k == 'M']
    best = max(R, key=lambda x: iou(b, x[0]), default=None)
    return best[1] if best and iou(b, best[0]) > 0.5 else None
# switch events: the frame a GT person's track id changes
events = []; last = {}
for fr in range(1, 262):
    inv = {g: t for t, g in own[fr].items()}
    for g, t in inv.items():
        if g in last and last[g] != t: events.append((fr, g, last[g], t))
        last[g] = t
causes = Counter(); percam = Counter(); frames = []
for fr, g, t_old, t_new in events:
    flags = set()
    for f in range(max(1, fr - 3), fr + 1):
        for c in range(4):
            rows = D.get((f, c), [])
            refbox = [rb for k, t, rb, s, _ in ref.get((f, c), []) if k == 'M' and refown[f].get(t) == g]
            labs = {t: label(f, c, b) for k, t, b, s, _ in rows if k == 'M'}
            exists = any(label(f, c, b) == g for k, t, b, s, _ in rows)
            if refbox and not exists: flags.add('own box missing in a camera (FRCNN miss)'); percam[c] += 1
            for k, t, b, s, sj in rows:
                if k == 'M' and t == t_old:
                    l = label(f, c, b)
                    if l is None: flags.add('old track took an extra (no FairMOT counterpart) box')
                    elif l != g: flags.add("old track took another person's box")
                    if s < 0.9: flags.add('old track took a box scoring < 0.9')
        tl = defaultdict(set)
        for c in range(4):
            for k, t, b, s, _ in D.get((f, c), []):
                if k == 'M' and t == t_old:
                    l = label(f, c, b)
                    if l: tl[t].add(l)
        if any(len(v) > 1 for v in tl.values()): flags.add('cameras disagree (old track got boxes of 2+ people in one frame)')
    for fl in flags: causes[fl] += 1
    frames.append(fr)
print('switch events (ground 1 m, greedy):', len(events))
for k, v in causes.most_common(): print('  %3d  %s' % (v, k))
print('  own-box-missing camera-frames by camera:', dict(sorted(percam.items())))
h = Counter(f // 20 * 20 for f in frames); print('  events by 20-frame bin:', dict(sorted(h.items())))
