def proj(P, X):
    u = [sum(P[r][k]*X[k] for k in range(3)) + P[r][3] for r in range(3)]
    return (u[0]/u[2], u[1]/u[2], u[2])
def gtbox(P, g):
    _, x, y, z, hx, hy, hz = g
    pts = [proj(P, (x+s*hx*(a==0), y+s*hy*(a==1), z+s*hz*(a==2))) for a in range(3) for s in (-1, 1)]
    us = [p[0] for p in pts]; vs = [p[1] for p in pts]
    return [min(us), min(vs), max(us), max(vs)], proj(P, (x, y, z))[2]
def iou(a, b):
    iw = min(a[2], b[2]) - max(a[0], b[0]); ih = min(a[3], b[3]) - max(a[1], b[1])
    if iw <= 0 or ih <= 0: return 0
    i = iw*ih
    return i / ((a[2]-a[0])*(a[3]-a[1]) + (b[2]-b[0])*(b[3]-b[1]) - i)
def cov(a, b):
    iw = min(a[2], b[2]) - max(a[0], b[0]); ih = min(a[3], b[3]) - max(a[1], b[1])
    if iw <= 0 or ih <= 0: return 0
    return iw*ih/((a[2]-a[0])*(a[3]-a[1]))
