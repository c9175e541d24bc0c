"""Independent, slow, float64 references for the evaluator tests (plain loops, written from the
definitions in docs/reference-implementation.md §25-§27 and the KITTI devkit's rules)."""
import math


def corners(box):
    """BEV corners of (x, z, l, w, ry): heading (cos ry, -sin ry) and its normal in (x, z)."""
    x, z, length, w, ry = (float(v) for v in box)
    head = (math.cos(ry), -math.sin(ry))
    side = (math.sin(ry), math.cos(ry))
    return [(x + sa * length / 2 * head[0] + sb * w / 2 * side[0],
             z + sa * length / 2 * head[1] + sb * w / 2 * side[1])
            for sa, sb in ((1, 1), (-1, 1), (-1, -1), (1, -1))]


def _inside(p, poly, eps=1e-12):
    n = len(poly)
    signs = [(poly[(i + 1) % n][0] - poly[i][0]) * (p[1] - poly[i][1])
             - (poly[(i + 1) % n][1] - poly[i][1]) * (p[0] - poly[i][0]) for i in range(n)]
    return all(s >= -eps for s in signs) or all(s <= eps for s in signs)


def _segment_hit(p1, p2, q1, q2):
    d = (p2[0] - p1[0]) * (q2[1] - q1[1]) - (p2[1] - p1[1]) * (q2[0] - q1[0])
    if abs(d) < 1e-15:
        return None
    t = ((q1[0] - p1[0]) * (q2[1] - q1[1]) - (q1[1] - p1[1]) * (q2[0] - q1[0])) / d
    u = ((q1[0] - p1[0]) * (p2[1] - p1[1]) - (q1[1] - p1[1]) * (p2[0] - p1[0])) / d
    if -1e-12 <= t <= 1 + 1e-12 and -1e-12 <= u <= 1 + 1e-12:
        return (p1[0] + t * (p2[0] - p1[0]), p1[1] + t * (p2[1] - p1[1]))
    return None


def intersection_area(box_a, box_b):
    """Vertex enumeration (not the library's clipping): corners inside the other box plus edge
    crossings, sorted by angle about their mean, shoelace area."""
    a, b = corners(box_a), corners(box_b)
    pts = [p for p in a if _inside(p, b)] + [p for p in b if _inside(p, a)]
    for i in range(4):
        for j in range(4):
            hit = _segment_hit(a[i], a[(i + 1) % 4], b[j], b[(j + 1) % 4])
            if hit is not None:
                pts.append(hit)
    if len(pts) < 3:
        return 0.0
    cx, cz = sum(p[0] for p in pts) / len(pts), sum(p[1] for p in pts) / len(pts)
    pts.sort(key=lambda p: math.atan2(p[1] - cz, p[0] - cx))
    return abs(sum(pts[i][0] * pts[(i + 1) % len(pts)][1] - pts[(i + 1) % len(pts)][0] * pts[i][1]
                   for i in range(len(pts)))) / 2


def iou(gt, gi, dt, di, metric, dt_rotation_offset=0.0):
    """BEV or camera 3D IoU of gt object gi and detection di (dicts of one frame)."""
    gl, gd, gr = gt["location"][gi], gt["dimensions"][gi], gt["rotation_y"][gi]
    dl, dd, dr = dt["location"][di], dt["dimensions"][di], dt["rotation_y"][di] + dt_rotation_offset
    inter = intersection_area((gl[0], gl[2], gd[0], gd[2], gr), (dl[0], dl[2], dd[0], dd[2], dr))
    if metric == "bev":
        union = gd[0] * gd[2] + dd[0] * dd[2] - inter
    else:
        dy = min(gl[1], dl[1]) - max(gl[1] - gd[1], dl[1] - dd[1])
        inter *= max(dy, 0.0)
        union = gd[0] * gd[1] * gd[2] + dd[0] * dd[1] * dd[2] - inter
    return inter / union if union > 0 else 0.0


# ---- flags: 0 counts, 1 ignored, -1 not taking part -------------------------------------------

def tj4d_flags(gt, dt, cls, level):
    """Ref §27: range levels from |location| (0 < r <= 50: 0, 50 < r <= 70: 1, else 2), cumulative."""
    g = []
    for i, name in enumerate(gt["name"]):
        x, y, z = gt["location"][i]
        r = math.sqrt(x * x + y * y + z * z)
        lvl = 0 if 0 < r <= 50 else (1 if 50 < r <= 70 else 2)
        if name.lower() != cls.lower():
            g.append(-1)
        else:
            g.append(1 if lvl > level else 0)
    d = [0 if name.lower() == cls.lower() else -1 for name in dt["name"]]
    return g, d


def vod_flags(gt, dt, cls, roi):
    """Ref §25: height <= 40 px or occlusion > 4 ignores a GT; detections: height < 40 px first,
    then (roi) the corridor, then the class."""
    def out(loc):
        return loc[0] < -4 or loc[0] > 4 or loc[2] > 25
    neighbour = {"car": "van", "pedestrian": "person_sitting"}.get(cls.lower())
    g = []
    for i, name in enumerate(gt["name"]):
        ignore = gt["occluded"][i] > 4 or gt["bbox"][i][3] - gt["bbox"][i][1] <= 40 or (roi and out(gt["location"][i]))
        if name.lower() == cls.lower():
            g.append(1 if ignore else 0)
        elif name.lower() == neighbour:
            g.append(1)
        else:
            g.append(-1)
    d = []
    for i, name in enumerate(dt["name"]):
        if abs(dt["bbox"][i][3] - dt["bbox"][i][1]) < 40 or (roi and out(dt["location"][i])):
            d.append(1)
        else:
            d.append(0 if name.lower() == cls.lower() else -1)
    return g, d


def kitti_flags(gt, dt, cls, level):
    """KITTI benchmark: a GT is ignored above the level's occlusion / truncation or at or below its
    height (40, 25, 25 px); detections below the height are ignored whatever their class."""
    min_h, max_occ, max_trunc = (40, 25, 25)[level], (0, 1, 2)[level], (0.15, 0.3, 0.5)[level]
    neighbour = {"car": "van", "pedestrian": "person_sitting"}.get(cls.lower())
    g = []
    for i, name in enumerate(gt["name"]):
        ignore = (gt["occluded"][i] > max_occ or gt["truncated"][i] > max_trunc
                  or gt["bbox"][i][3] - gt["bbox"][i][1] <= min_h)
        if name.lower() == cls.lower():
            g.append(1 if ignore else 0)
        else:
            g.append(1 if name.lower() == neighbour else -1)
    d = []
    for i, name in enumerate(dt["name"]):
        if abs(dt["bbox"][i][3] - dt["bbox"][i][1]) < min_h:
            d.append(1)
        else:
            d.append(0 if name.lower() == cls.lower() else -1)
    return g, d


# ---- the KITTI procedure, literally ------------------------------------------------------------

def thresholds_from(tp_scores, num_gt):
    scores = sorted(tp_scores, reverse=True)
    out, current = [], 0.0
    for i, s in enumerate(scores):
        left = (i + 1) / num_gt
        right = (i + 2) / num_gt if i < len(scores) - 1 else left
        if i < len(scores) - 1 and (right - current) < (current - left):
            continue
        out.append(s)
        current += 1 / 40.0
    return out


def _match_frame(ious, gflags, dflags, scores, min_overlap, thresh):
    """One frame. thresh None: pass 1 (by score, all detections); else pass 2 (by overlap)."""
    assigned = [False] * len(dflags)
    tp, tp_scores = 0, []
    for i, gf in enumerate(gflags):
        if gf == -1:
            continue
        best, best_score, best_overlap, best_ignored = None, None, 0.0, False
        for j, df in enumerate(dflags):
            if df == -1 or assigned[j] or (thresh is not None and scores[j] < thresh):
                continue
            o = ious[i][j]
            if o <= min_overlap:
                continue
            if thresh is None:
                if best is None or scores[j] > best_score:
                    best, best_score = j, scores[j]
            elif df == 0 and (best is None or best_ignored or o > best_overlap):
                best, best_overlap, best_ignored = j, o, False
            elif df == 1 and best is None:
                best, best_ignored = j, True
        if best is None:
            continue
        assigned[best] = True
        if gf == 0 and dflags[best] == 0:
            tp += 1
            tp_scores.append(scores[best])
    fp = sum(1 for j, df in enumerate(dflags)
             if df == 0 and not assigned[j] and (thresh is None or scores[j] >= thresh))
    return tp, fp, tp_scores


def iou_tables(gt_annos, dt_annos, metric, dt_rotation_offset=0.0):
    """Per frame, the [gt][det] IoU table."""
    return [[[iou(gt, i, dt, j, metric, dt_rotation_offset) for j in range(len(dt["name"]))]
             for i in range(len(gt["name"]))] for gt, dt in zip(gt_annos, dt_annos)]


def precisions(tables, gt_annos, dt_annos, cls, flags_fn, min_overlap):
    """The 41 interpolated precisions (NaN where tp + fp == 0 at a threshold)."""
    frames = []
    num_gt = 0
    for ious, gt, dt in zip(tables, gt_annos, dt_annos):
        gflags, dflags = flags_fn(gt, dt, cls)
        frames.append((ious, gflags, dflags, list(dt["score"])))
        num_gt += sum(1 for f in gflags if f == 0)
    tp_scores = []
    for fr in frames:
        tp_scores += _match_frame(*fr, min_overlap, None)[2]
    prec = []
    for t in thresholds_from(tp_scores, num_gt):
        tp = fp = 0
        for fr in frames:
            a, b, _ = _match_frame(*fr, min_overlap, t)
            tp, fp = tp + a, fp + b
        prec.append(tp / (tp + fp) if tp + fp else float("nan"))
    prec = [max(prec[i:]) for i in range(len(prec))] + [0.0] * (41 - len(prec))
    return prec


def ap_r11(prec):
    return sum(prec[i] for i in range(0, 41, 4)) / 11 * 100


def ap_r40(prec):
    return sum(prec[1:]) / 40 * 100


def ap_sum41(prec):
    return sum(prec) / 40 * 100
