#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Loop-closure error vs intra-submap DR drift (read-only over build/missions/*).

Usage: python3 scripts/analyse_loop_closures.py [MISSIONS_DIR]   (default build/missions, as
written by ctest -L system); see docs/loop-closures.md, "Why accepted closures are wrong".

For every ICP attempt with a measured XYH (accepted, and converged rejected ones):
  eval   : measured vs RelativeXYH(truth_base_c, truth_base_q)   (as evaluation.cpp CheckLoopClosure)
  mid    : drift model: cloud k is, around its middle scan m, a rigid copy of the world seen from the
           "effective base" E_k = T_m (DR_b^-1 DR_m)^-1 (true mid pose, DR base->mid undone).
           ICP should then measure RelativeXYH(E_c, E_q).  err_mid = measured vs that.
           (Equivalent to re-anchoring: D_c^-1 (+) measured (+) D_q vs truth mid->mid.)
  fit    : same but E_k from a least-squares planar rigid fit (yaw + xyz) of submap k's whole cloud
           (map.ply, brought to base frame with the g2o estimate) onto its true hit points
           (map_truth.ply, brought to the true base frame).
  ovl    : like fit but only over the points of each submap whose true position lies within 0.3 m
           of a true point of the other submap (what a perfect ICP would see).
Drift of submap k: d_k = (DR base->mid) vs (truth base->mid): |dxy| m, dyaw deg.
"""
import json, math, os, struct, sys, glob

ROOT = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'build', 'missions')
XY_TOL, YAW_TOL = 0.1, math.radians(2.0)
MID = 50            # scan index (0-based) of the "middle" scan in a 100-scan submap
SCANS = 100
OVL_R = 0.3
STRIDE = 2          # subsampling for the overlap search (CPU)

def wrap(a):
    a = math.fmod(a + math.pi, 2 * math.pi)
    if a < 0: a += 2 * math.pi
    return a - math.pi

def quat_to_R(qx, qy, qz, qw):
    n = math.sqrt(qx*qx+qy*qy+qz*qz+qw*qw); qx, qy, qz, qw = qx/n, qy/n, qz/n, qw/n
    return [[1-2*(qy*qy+qz*qz), 2*(qx*qy-qz*qw), 2*(qx*qz+qy*qw)],
            [2*(qx*qy+qz*qw), 1-2*(qx*qx+qz*qz), 2*(qy*qz-qx*qw)],
            [2*(qx*qz-qy*qw), 2*(qy*qz+qx*qw), 1-2*(qx*qx+qy*qy)]]

def mm(A, B): return [[sum(A[i][k]*B[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
def mv(A, v): return [sum(A[i][k]*v[k] for k in range(3)) for i in range(3)]
def tr(A): return [[A[j][i] for j in range(3)] for i in range(3)]
def compose(a, b): return (mm(a[0], b[0]), [x+y for x, y in zip(mv(a[0], b[1]), a[1])])
def inv(a): Rt = tr(a[0]); return (Rt, [-x for x in mv(Rt, a[1])])
def apply(a, p): return [x+y for x, y in zip(mv(a[0], p), a[1])]
def yaw(R): return math.atan2(R[1][0], R[0][0])
def Rz(th):
    c, s = math.cos(th), math.sin(th); return [[c, -s, 0], [s, c, 0], [0, 0, 1]]

def rel_xyh(a, b):  # geometry::RelativeXYH
    ya, yb = yaw(a[0]), yaw(b[0]); c, s = math.cos(ya), math.sin(ya)
    dx, dy = b[1][0]-a[1][0], b[1][1]-a[1][1]
    return (c*dx+s*dy, -s*dx+c*dy, wrap(yb-ya))

def xyh_err(m, t): return (math.hypot(m[0]-t[0], m[1]-t[1]), abs(wrap(m[2]-t[2])))

def read_tum(p):
    out = []
    for line in open(p):
        f = line.split()
        if len(f) != 8: continue
        v = list(map(float, f))
        out.append((round(v[0]*1e6), (quat_to_R(*v[4:8]), v[1:4])))
    return out

def read_ply(p):
    with open(p, 'rb') as f:
        data = f.read()
    h = data.index(b'end_header\n') + len(b'end_header\n')
    n = int([l for l in data[:h].decode().splitlines() if l.startswith('element vertex')][0].split()[2])
    vals = struct.unpack_from('<%df' % (3*n), data, h)
    return [vals[3*i:3*i+3] for i in range(n)]

def read_g2o(p):
    v = {}
    for line in open(p):
        f = line.split()
        if f and f[0] == 'VERTEX_SE3:QUAT':
            x = list(map(float, f[2:9])); v[int(f[1])] = (quat_to_R(*x[3:7]), x[0:3])
    return v

def planar_fit(src, dst):
    """S (yaw about z + xyz) minimising sum |dst - S src|^2."""
    n = len(src)
    if n < 10: return None
    cs = [sum(p[i] for p in src)/n for i in range(3)]; cd = [sum(p[i] for p in dst)/n for i in range(3)]
    sxx = sxy = 0.0
    for s, d in zip(src, dst):
        ax, ay, bx, by = s[0]-cs[0], s[1]-cs[1], d[0]-cd[0], d[1]-cd[1]
        sxx += ax*bx + ay*by; sxy += ax*by - ay*bx
    th = math.atan2(sxy, sxx); R = Rz(th); rc = mv(R, cs)
    return (R, [cd[i]-rc[i] for i in range(3)])

def grid(pts, r):
    g = {}
    for i, p in enumerate(pts):
        g.setdefault((math.floor(p[0]/r), math.floor(p[1]/r), math.floor(p[2]/r)), []).append(i)
    return g

def near_mask(pts, other_grid, other_pts, r):
    r2 = r*r; out = []
    for i, p in enumerate(pts):
        kx, ky, kz = math.floor(p[0]/r), math.floor(p[1]/r), math.floor(p[2]/r); hit = False
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                for dz in (-1, 0, 1):
                    for j in other_grid.get((kx+dx, ky+dy, kz+dz), ()):
                        q = other_pts[j]
                        if (p[0]-q[0])**2+(p[1]-q[1])**2+(p[2]-q[2])**2 < r2: hit = True; break
                    if hit: break
                if hit: break
            if hit: break
        out.append(hit)
    return out

def analyse(mdir):
    ev = [json.loads(l) for l in open(os.path.join(mdir, 'events.jsonl'))]
    met = json.load(open(os.path.join(mdir, 'metrics.json')))
    truth, dr = read_tum(os.path.join(mdir, 'trajectory_truth.tum')), read_tum(os.path.join(mdir, 'trajectory_deadreckoning.tum'))
    base_stamp = {e['submap']: e['stamp_us'] for e in ev if e['event'] == 'submap'}
    idx = {s: i for i, (s, _) in enumerate(truth)}
    for k, s in base_stamp.items():
        assert idx[s] == k*SCANS, (mdir, k, s, idx.get(s))
        assert dr[idx[s]][0] == s
    def pose(traj, k, j): return traj[k*SCANS + j][1]
    # per-submap drift model
    sub = {}
    for k in base_stamp:
        Tb, Tm, Db, Dm = pose(truth, k, 0), pose(truth, k, MID), pose(dr, k, 0), pose(dr, k, MID)
        G, D = compose(inv(Tb), Tm), compose(inv(Db), Dm)       # base->mid, truth and DR
        dxy = math.hypot(D[1][0]-G[1][0], D[1][1]-G[1][1]); dyaw = wrap(yaw(D[0])-yaw(G[0]))
        E = compose(Tm, inv(D))
        sub[k] = dict(Tb=Tb, Tm=Tm, D=D, G=G, E=E, dxy=dxy, dyaw=dyaw)
    # clouds (base frames), full-cloud fit
    est = read_g2o(os.path.join(mdir, 'graph.g2o'))
    cl, clt = read_ply(os.path.join(mdir, 'map.ply')), read_ply(os.path.join(mdir, 'map_truth.ply'))
    npts = len(cl) // len(est) if est else 0
    cloud, tcloud = {}, {}
    for k in sorted(est):
        if k not in sub: continue
        xi, ti = inv(est[k]), inv(sub[k]['Tb'])
        cloud[k] = [apply(xi, p) for p in cl[k*npts:(k+1)*npts]]
        tcloud[k] = [apply(ti, p) for p in clt[k*npts:(k+1)*npts]]
        S = planar_fit(cloud[k], tcloud[k]); sub[k]['Efit'] = compose(sub[k]['Tb'], S)
        res = [math.dist(apply(S, a), b) for a, b in zip(cloud[k], tcloud[k])]
        sub[k]['fit_rms'] = math.sqrt(sum(r*r for r in res)/len(res))
    # attempts
    acc = {(a['query'], a['candidate']): a for a in met['loop_closures']['accepted_list']}
    rows = []
    for e in ev:
        if e['event'] != 'loop_closure' or 'measured_xyh' not in e: continue
        q, c = e['query'], e['candidate']
        if not (e['accepted'] or e.get('converged')): continue
        m = e['measured_xyh']
        t = rel_xyh(sub[c]['Tb'], sub[q]['Tb'])
        xe, ye = xyh_err(m, t)
        r = dict(mission=os.path.basename(mdir), q=q, c=c, accepted=e['accepted'], reason=e['reason'],
                 rmse=e['rmse_m'], inl=e['inlier_ratio'], xy=xe, yaw=math.degrees(ye), ok=xe < XY_TOL and ye < YAW_TOL,
                 da=(sub[c]['dxy'], math.degrees(sub[c]['dyaw'])), db=(sub[q]['dxy'], math.degrees(sub[q]['dyaw'])),
                 meas=m, truth=t)
        if e['accepted']:
            a = acc[(q, c)]
            r['metrics_ok'] = a['correct'] == r['ok'] and abs(a['xy_error_m']-xe) < 1e-6 and abs(a['yaw_error_deg']-r['yaw']) < 1e-5
        # mid re-anchoring as the evaluation would see it: M_mid = D_c^-1 (+) M (+) D_q (SE2) vs truth mid->mid
        def se2(x, y, h): return (Rz(h), [x, y, 0.0])
        def p2(P): return se2(P[1][0], P[1][1], yaw(P[0]))
        Mm = compose(compose(inv(p2(sub[c]['D'])), se2(*m)), p2(sub[q]['D']))
        x4, y4 = xyh_err((Mm[1][0], Mm[1][1], yaw(Mm[0])), rel_xyh(sub[c]['Tm'], sub[q]['Tm']))
        r['reanchor'] = (x4, math.degrees(y4), x4 < XY_TOL and y4 < YAW_TOL)
        x5, y5 = xyh_err(rel_xyh(sub[c]['E'], sub[q]['E']), t); r['mid_offset'] = (x5, math.degrees(y5))
        for key, Ec, Eq in (('mid', sub[c]['E'], sub[q]['E']), ('fit', sub[c].get('Efit'), sub[q].get('Efit'))):
            if Ec is None or Eq is None: continue
            x2, y2 = xyh_err(m, rel_xyh(Ec, Eq)); r[key] = (x2, math.degrees(y2), x2 < XY_TOL and y2 < YAW_TOL)
        # overlap-restricted fit (truth world coords)
        if c in cloud and q in cloud:
            wc = [apply(sub[c]['Tb'], p) for p in tcloud[c][::STRIDE]]; wq = [apply(sub[q]['Tb'], p) for p in tcloud[q][::STRIDE]]
            mc = near_mask(wc, grid(wq, OVL_R), wq, OVL_R); mq = near_mask(wq, grid(wc, OVL_R), wc, OVL_R)
            def ofit(k, mask):
                src = [p for p, h in zip(cloud[k][::STRIDE], mask) if h]; dst = [p for p, h in zip(tcloud[k][::STRIDE], mask) if h]
                S = planar_fit(src, dst); return None if S is None else compose(sub[k]['Tb'], S)
            Ec, Eq = ofit(c, mc), ofit(q, mq)
            if Ec and Eq:
                x2, y2 = xyh_err(m, rel_xyh(Ec, Eq)); r['ovl'] = (x2, math.degrees(y2), x2 < XY_TOL and y2 < YAW_TOL)
                # what the drift alone does to the base-anchored answer (ideal ICP vs truth)
                x3, y3 = xyh_err(rel_xyh(Ec, Eq), t); r['ovl_vs_truth'] = (x3, math.degrees(y3))
            r['ovl_frac'] = (sum(mc)/len(mc), sum(mq)/len(mq))
        rows.append(r)
    return rows, sub

def pearson(x, y):
    n = len(x); mx, my = sum(x)/n, sum(y)/n
    sx = math.sqrt(sum((a-mx)**2 for a in x)); sy = math.sqrt(sum((b-my)**2 for b in y))
    return sum((a-mx)*(b-my) for a, b in zip(x, y))/(sx*sy) if sx and sy else float('nan')

def main():
    allrows = []
    for md in sorted(glob.glob(os.path.join(ROOT, '*'))):
        if not os.path.exists(os.path.join(md, 'metrics.json')): continue
        rows, sub = analyse(md)
        allrows += rows
        print('# %s: submap drift |dxy| mean %.3f m, |dyaw| mean %.2f deg, cloud rigid-fit rms mean %.3f m' % (
            os.path.basename(md), sum(s['dxy'] for s in sub.values())/len(sub),
            sum(abs(math.degrees(s['dyaw'])) for s in sub.values())/len(sub),
            sum(s.get('fit_rms', 0) for s in sub.values())/len(sub)), file=sys.stderr)
    fmt = lambda t: '%.3f/%.2f%s' % (t[0], t[1], '' if len(t) < 3 else (' ok' if t[2] else ' WRONG'))
    print('mission q c acc reason | eval xy/yaw | drift_c xy/yaw | drift_q xy/yaw | mid | fit | ovl | ideal-ICP vs truth | ovl_frac | metrics_match')
    seen = set(); uniq = []
    for r in allrows:
        key = (r['q'], r['c'], tuple(r['meas']))
        dup = key in seen; seen.add(key)
        if not dup: uniq.append(r)
        print('%s%s %d %d %s %s | %s | %.3f/%.2f | %.3f/%.2f | %s | %s | %s | %s | %s | %s' % (
            r['mission'], ' (dup)' if dup else '', r['q'], r['c'], 'A' if r['accepted'] else '-', r['reason'],
            fmt((r['xy'], r['yaw'], r['ok'])), *r['da'], *r['db'],
            fmt(r['mid']) + ' [re-anchored ' + fmt(r['reanchor']) + '; drift offset %.3f/%.2f]' % r['mid_offset'], fmt(r['fit']) if 'fit' in r else '', fmt(r['ovl']) if 'ovl' in r else '',
            fmt(r['ovl_vs_truth']) if 'ovl_vs_truth' in r else '',
            '%.2f/%.2f' % r['ovl_frac'] if 'ovl_frac' in r else '', r.get('metrics_ok', '')))
    for name, sel in (('accepted (unique)', [r for r in uniq if r['accepted']]),
                      ('all converged attempts (unique)', uniq)):
        n = len(sel)
        if not n: continue
        print('\n== %s: n=%d' % (name, n))
        for k in ('ok',):
            print('correct as evaluated: %d/%d' % (sum(r['ok'] for r in sel), n))
        for k in ('mid', 'reanchor', 'fit', 'ovl'):
            s = [r for r in sel if k in r]
            print('correct after %s correction: %d/%d' % (k, sum(r[k][2] for r in s), len(s)))
        dsum = [r['da'][0]+r['db'][0] for r in sel]; xy = [r['xy'] for r in sel]
        ysum = [abs(r['da'][1])+abs(r['db'][1]) for r in sel]; yw = [r['yaw'] for r in sel]
        print('pearson(xy error, |d_c|+|d_q| xy) = %.2f ; pearson(yaw error, |dyaw_c|+|dyaw_q|) = %.2f' % (pearson(xy, dsum), pearson(yw, ysum)))
        print('pearson(xy error, mid-model drift offset xy) = %.2f ; yaw %.2f' % (pearson(xy, [r['mid_offset'][0] for r in sel]), pearson(yw, [r['mid_offset'][1] for r in sel])))
        s = [r for r in sel if 'ovl' in r]
        print('pearson(xy error, ideal-ICP-vs-truth xy) = %.2f' % pearson([r['xy'] for r in s], [r['ovl_vs_truth'][0] for r in s]))
        for k in ('mid', 'fit', 'ovl'):
            s = [r for r in sel if k in r]
            print('mean xy err: eval %.3f -> %s %.3f ; mean yaw err: eval %.2f -> %s %.2f' % (
                sum(r['xy'] for r in s)/len(s), k, sum(r[k][0] for r in s)/len(s), sum(r['yaw'] for r in s)/len(s), k, sum(r[k][1] for r in s)/len(s)))

if __name__ == '__main__':
    main()
