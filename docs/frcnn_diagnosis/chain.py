import sys
exec(open('/tmp/frc/lab.py').read().split("dump, trf = sys.argv[1]")[0])
from collections import Counter
dump, trf = sys.argv[1], sys.argv[2]
D = load_dump(dump); own = owners(trf)
cnt = Counter()
for (fr, c), rows in D.items():
    R = [(rb, refown[fr].get(t)) for k, t, rb, s, _ in ref.get((fr, c), []) if k == 'M']
    def lab(b):
        best = max(R, key=lambda x: iou(b, x[0]), default=None)
        return best[1] if best and iou(b, best[0]) > 0.5 else None
    prev = own.get(fr - 1, {}); inv = {g: t for t, g in prev.items()}
    took = {t: lab(b) for k, t, b, s, _ in rows if k == 'M'}
    gts_present = {lab(b) for k, t, b, s, _ in rows} - {None}
    for t, l in took.items():
        o = prev.get(t)
        if o is None or l is None or l == o: continue
        # wrong take: person l's box taken by track of person o
        yt = inv.get(l)
        own_box_here = o in gts_present
        if yt is None: k = "Y has no track"
        elif yt not in took: k = "Y's track took nothing in this camera"
        else: k = "Y's track took another box (%s)" % ('its own?? ' if took[yt] == l else 'someone else/extra')
        cnt[k + (' | X own box present' if own_box_here else ' | X own box absent')] += 1
for k, v in cnt.most_common(): print('%4d %s' % (v, k))
