#!/usr/bin/python3
"""Marks every cell of a Scanning Bee gantry tile: lattice sites from the image, labels by eye.

How the marks in marked_cells.json were made (README.md):

  make_marks.py sites  IMAGE SITES.json [--spacing PX [--angles FROM,TO,STEP] [--seeds I,J,...] | --vectors AX,AY,BX,BY]
                                                   # every lattice site of the tile, numbered
  make_marks.py crops  IMAGE SITES.json PREFIX     # four full-resolution quarter crops with the numbers
  make_marks.py marks  IMAGES_DIR OUT.json labels/image_N.txt ...   # sites + labels -> COCO-like marks

A site list comes from the image alone (no detector of combmap's is used, so the marks do not
inherit a detector's misses): the tile is undistorted with the camera's plumb-bob model
(camera_info.csv), the lattice vectors are the autocorrelation's first ring, its phase the dark
open cells (local-contrast blobs) that agree on one lattice; every site of that lattice within the
tile is kept, moved by the residuals of the nearest cells that agree, then centred on the cell's
walls where a hexagonal wall outline fits (sites in view only), and mapped back into the raw tile.
Where bees cover most of a tile the autocorrelation's ring can be another period (two peaks of
unequal length): `sites` then stops, and `--spacing` (the undistorted spacing guessed by eye, px)
finds the vectors instead by trying spacings within +-12 px and orientations (`--angles`, degrees)
for the lattice that most dark cells (or the `--seeds`, indices into them, checked by eye) lie on;
or `--vectors` gives the two lattice vectors by eye (undistorted px) for the fit to start from.
A label file's `lattice: spacing PX [angles F,T,S] [seeds I,J,...]` or `lattice: vectors
AX,AY,BX,BY` line makes `marks` rebuild the sites the same way.
Each site's label (open, capped, cell_under_bee, none) is decided by eye on the crops and kept in
labels/IMAGE.txt. Needs Debian's python3-opencv and python3-numpy.
"""
import json
import sys
from pathlib import Path

import cv2
import numpy as np

# The Scanning Bee camera (camera_info.csv): K and plumb-bob D.
K = np.array([[2102.357666015625, 0, 1048.859375], [0, 2093.36474609375, 554.166748046875], [0, 0, 1]])
D = np.array([-0.3014509975910187, 0.20257699489593506, 0.0012929999502375722, 0.0012049999786540866, 0.478083997964859])
WORKER_SPACING_MM = 5.3
LABELS = {"open": 1, "capped": 2, "cell_under_bee": 3}


def undistorted(image):
    return cv2.undistort(image, K, D, None, K)


def to_undistorted(points):
    """Raw tile pixels -> undistorted pixel positions (camera matrix K)."""
    return cv2.undistortPoints(np.asarray(points, np.float64).reshape(-1, 1, 2), K, D, P=K).reshape(-1, 2)


def to_raw(points):
    """Undistorted pixel positions (camera matrix K) -> raw tile pixels."""
    n = np.c_[(points[:, 0] - K[0, 2]) / K[0, 0], (points[:, 1] - K[1, 2]) / K[1, 1], np.ones(len(points))]
    raw, _ = cv2.projectPoints(n.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), K, D)
    return raw.reshape(-1, 2)


def lattice_vectors(und):
    """Two lattice vectors 60 degrees apart: the strongest peaks of the autocorrelation's first ring."""
    s = 0.25
    g = cv2.resize(und, None, fx=s, fy=s, interpolation=cv2.INTER_AREA).astype(np.float32)
    g -= cv2.GaussianBlur(g, (0, 0), 8)
    g -= g.mean()
    f = np.fft.fft2(g)
    ac = np.fft.fftshift(np.real(np.fft.ifft2(f * np.conj(f))))
    h, w = ac.shape
    cy, cx = h // 2, w // 2
    yy, xx = np.mgrid[0:h, 0:w]
    ring = np.where((np.hypot(yy - cy, xx - cx) > 28) & (np.hypot(yy - cy, xx - cx) < 48), ac, -np.inf)
    peaks = []
    for _ in range(6):
        y0, x0 = np.unravel_index(np.argmax(ring), ring.shape)
        dx = 0.5 * (ac[y0, x0 - 1] - ac[y0, x0 + 1]) / (ac[y0, x0 - 1] - 2 * ac[y0, x0] + ac[y0, x0 + 1])
        dy = 0.5 * (ac[y0 - 1, x0] - ac[y0 + 1, x0]) / (ac[y0 - 1, x0] - 2 * ac[y0, x0] + ac[y0 + 1, x0])
        peaks.append(np.array([x0 + dx - cx, y0 + dy - cy]) / s)
        ring[np.hypot(yy - y0, xx - x0) < 12] = -np.inf
    a = peaks[0]
    for p in peaks[1:]:
        if 50 < np.degrees(np.arccos(np.clip(np.dot(a, p) / np.linalg.norm(a) / np.linalg.norm(p), -1, 1))) < 70:
            if abs(np.linalg.norm(p) / np.linalg.norm(a) - 1) > 0.1:  # a hexagon's sides are equal: not its ring
                break
            return a, p
    raise SystemExit("no hexagonal lattice found in the autocorrelation: give the spacing (--spacing PX)")


def scanned_lattice_vectors(seeds, spacing_guess, angles_deg):
    """Two lattice vectors 60 degrees apart on which the most seeds lie (within 0.15 spacing), over
    spacings within +-12 px of the guess and the orientations given."""
    best = None
    for sp in np.arange(spacing_guess - 12, spacing_guess + 13, 2.0):
        for th in np.radians(angles_deg):
            a = sp * np.array([np.cos(th), np.sin(th)])
            b = sp * np.array([np.cos(th + np.pi / 3), np.sin(th + np.pi / 3)])
            for o in seeds:
                uv = np.linalg.inv(np.c_[a, b]) @ (seeds - o).T
                n = (np.hypot(*(np.c_[a, b] @ (uv - np.round(uv)))) < 0.15 * sp).sum()
                if best is None or n > best[0]:
                    best = (n, a, b)
    return best[1], best[2]


def dark_cells(und, spacing):
    """Centres of dark round blobs a cell wide (open cells; also some bee parts, rejected by the fit)."""
    s = 0.5
    g = cv2.resize(und, None, fx=s, fy=s, interpolation=cv2.INTER_AREA).astype(np.float32)
    sp = spacing * s
    mask = (cv2.GaussianBlur(g, (0, 0), 2) < cv2.GaussianBlur(g, (0, 0), 0.7 * sp) - 4).astype(np.uint8)
    mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, np.ones((5, 5), np.uint8))
    dt = cv2.distanceTransform(mask, cv2.DIST_L2, 5)
    peak = cv2.dilate(dt, np.ones((int(0.5 * sp), int(0.5 * sp)), np.uint8))
    ys, xs = np.where((dt == peak) & (dt > 0.27 * sp))
    return np.c_[xs, ys] / s


def fit_lattice(seeds, a, b, tol=0.2):
    """Origin and vectors of the lattice most seeds agree on (within tol x spacing), least squares."""
    sp = np.linalg.norm(a)

    def agreeing(o):  # seeds within tol x spacing of the lattice through o
        uv = np.linalg.inv(np.c_[a, b]) @ (seeds - o).T
        return (np.hypot(*(np.c_[a, b] @ (uv - np.round(uv)))) < tol * sp).sum()

    o = max(seeds, key=agreeing)
    for _ in range(5):
        ij = np.round(np.linalg.inv(np.c_[a, b]) @ (seeds - o).T).T
        inl = np.hypot(*(seeds - (o + ij @ np.c_[a, b].T)).T) < tol * sp
        A = np.c_[np.ones(inl.sum()), ij[inl]]
        cx = np.linalg.lstsq(A, seeds[inl, 0], rcond=None)[0]
        cy = np.linalg.lstsq(A, seeds[inl, 1], rcond=None)[0]
        o, a, b = np.array([cx[0], cy[0]]), np.array([cx[1], cy[1]]), np.array([cx[2], cy[2]])
    return o, a, b, ij[inl].astype(int), seeds[inl]


def lattice_sites(image_path, spacing=None, angles_deg=None, seed_ids=None, vectors=None):
    """The sites of the tile's lattice: from the autocorrelation; with `spacing` (undistorted px)
    from a scan of spacings and `angles_deg` over the dark cells (or those of them in `seed_ids`);
    or fitted from the two lattice `vectors` given (undistorted px)."""
    image = cv2.imread(str(image_path), cv2.IMREAD_GRAYSCALE)
    if image is None:
        raise SystemExit(f"{image_path}: cannot read the image")
    und = undistorted(image)
    if vectors is not None:
        a, b = np.array(vectors[:2], float), np.array(vectors[2:], float)
        seeds = dark_cells(und, np.linalg.norm(a))
    elif spacing is None:
        a, b = lattice_vectors(und)
        seeds = dark_cells(und, np.linalg.norm(a))
    else:
        seeds = dark_cells(und, spacing)
        if seed_ids:
            seeds = seeds[list(seed_ids)]
        a, b = scanned_lattice_vectors(seeds, spacing, np.arange(0, 60, 1.0) if angles_deg is None else angles_deg)
    o, a, b, ij, agree = fit_lattice(seeds, a, b)
    spacing = (np.linalg.norm(a) + np.linalg.norm(b) + np.linalg.norm(a - b)) / 3
    predicted = o + ij @ np.c_[a, b].T
    residual = agree - predicted
    h, w = image.shape
    inside, margin = [], []  # sites in the raw tile; then those up to half a spacing beyond its edges
    for i in range(-30, 31):
        for j in range(-30, 31):
            p = o + i * a + j * b
            if not (-300 < p[0] < w + 300 and -300 < p[1] < h + 300):
                continue
            d = np.hypot(*(predicted - p).T)
            nn = np.argsort(d)[:5]
            wt = 1 / (d[nn] + spacing)
            q = p + (wt[:, None] * residual[nn]).sum(0) / wt.sum()
            r = to_raw(q[None])[0]
            site = dict(i=i, j=j, x=float(r[0]), y=float(r[1]), xu=float(q[0]), yu=float(q[1]))
            if 0 <= r[0] < w and 0 <= r[1] < h:
                inside.append(site)
            elif -0.5 * spacing <= r[0] < w + 0.5 * spacing and -0.5 * spacing <= r[1] < h + 0.5 * spacing:
                margin.append(site)  # centring may bring it into the tile
    sites = inside + margin  # numbered so: the labels of the inside sites keep their numbers
    return dict(image=Path(image_path).name, origin=o.tolist(), a=a.tolist(), b=b.tolist(), spacing_und_px=float(spacing),
                cells_agreeing=int(len(agree)), sites=sites)


def wall_template(a, b, spacing, s):
    r = int(0.8 * spacing * s)
    t = np.zeros((2 * r + 1, 2 * r + 1), np.float32)
    angles = sorted(np.arctan2(d[1], d[0]) for d in (a, b, a - b, -a, -b, b - a))
    rv = (spacing / 2) / np.cos(np.pi / 6) * s
    verts = [(r + rv * np.cos(q + np.pi / 6), r + rv * np.sin(q + np.pi / 6)) for q in angles]
    cv2.polylines(t, [np.round(np.array(verts) * 8).astype(np.int32)], True, 1.0, max(1, int(0.09 * spacing * s)), cv2.LINE_AA, shift=3)
    return t


def centre_on_walls(image, lat, in_view, placed, threshold=0.25):
    """Moves each site in view to where a hexagonal wall outline fits best (NCC > threshold, within
    0.25 spacing), or to where it was placed by eye (`placed`: site -> raw x, y); the other sites
    move as their fitted and placed neighbours did."""
    und = undistorted(image)
    a, b, spacing = np.array(lat["a"]), np.array(lat["b"]), lat["spacing_und_px"]
    s = 0.5
    g = cv2.resize(und, None, fx=s, fy=s, interpolation=cv2.INTER_AREA).astype(np.float32)
    g = cv2.GaussianBlur(g - cv2.GaussianBlur(g, (0, 0), spacing * s * 0.6), (0, 0), 1.0)
    t = wall_template(a, b, spacing, s)
    r, search = t.shape[0] // 2, int(0.25 * spacing * s)
    h, w = g.shape
    p = np.array([[q["xu"], q["yu"]] for q in lat["sites"]])
    moved, fit = p.copy(), np.full(len(p), -1.0)
    for k, (x, y) in enumerate(p * s):
        xi, yi = int(round(x)), int(round(y))
        x0, y0, x1, y1 = xi - r - search, yi - r - search, xi + r + search + 1, yi + r + search + 1
        if x0 < 0 or y0 < 0 or x1 > w or y1 > h:
            continue
        _, fit[k], _, loc = cv2.minMaxLoc(cv2.matchTemplate(g[y0:y1, x0:x1], t, cv2.TM_CCOEFF_NORMED))
        moved[k] = np.array([x0 + loc[0] + r + (x - xi), y0 + loc[1] + r + (y - yi)]) / s
    use = (fit > threshold) & in_view
    for k, xy in placed.items():  # a cell whose walls the outline misses, centred by eye
        moved[k] = to_undistorted([xy])[0]
        use[k] = True
    shift = moved - p
    for k in np.where(~use)[0]:
        if use.sum() == len(placed):  # no outline fits: a few sites placed by eye say nothing of the rest
            moved[k] = p[k]
            continue
        d = np.hypot(*(p[use] - p[k]).T)
        nn = np.argsort(d)[:5]
        wt = 1 / (d[nn] + spacing)
        moved[k] = p[k] + (wt[:, None] * shift[use][nn]).sum(0) / wt.sum()
    raw = to_raw(moved)
    for q, m, rr, f, u in zip(lat["sites"], moved, raw, fit, use):
        q.update(xu=float(m[0]), yu=float(m[1]), x=float(rr[0]), y=float(rr[1]), wall_fit=float(f), centred=bool(u))


LATTICE_SYNTAX = "spacing PX [angles FROM,TO,STEP] [seeds I,J,...], or vectors AX,AY,BX,BY"


def lattice_options(words):
    """Name / value words ('spacing 172 angles -30,30,1', as a label file's lattice: line or the
    sites command's --options give them) as keyword arguments of lattice_sites; None if malformed."""
    args = dict(zip(words[0::2], words[1::2]))
    if args.keys() == {"vectors"} and len(args["vectors"].split(",")) == 4:
        return dict(vectors=[float(t) for t in args["vectors"].split(",")])
    if len(words) % 2 or "spacing" not in args or set(args) - {"spacing", "angles", "seeds"}:
        return None
    return dict(spacing=float(args["spacing"]),
                angles_deg=np.arange(*map(float, args["angles"].split(","))) if "angles" in args else None,
                seed_ids=[int(t) for t in args["seeds"].split(",")] if "seeds" in args else None)


def read_lattice_line(path):
    """The label file's 'lattice: ...' line (LATTICE_SYNTAX) as keyword arguments of lattice_sites
    (none: the autocorrelation's lattice)."""
    for n, line in enumerate(Path(path).read_text().splitlines(), 1):
        name, _, rest = line.split("#")[0].strip().partition(":")
        if name.strip() != "lattice":
            continue
        options = lattice_options(rest.split())
        if options is None:
            raise SystemExit(f"{path}:{n}: expected 'lattice: {LATTICE_SYNTAX}'")
        return options
    return {}


def read_labels(path, n_sites):
    """labels/IMAGE.txt: 'label: id id ...' lines, every site once; 'at: id x y' places a site's
    centre by eye (raw tile px) where the lattice and the wall fit miss it; 'lattice: ...' (above)."""
    label_of, placed = {}, {}
    for n, line in enumerate(Path(path).read_text().splitlines(), 1):
        line = line.split("#")[0].strip()
        if not line:
            continue
        name, _, ids = line.partition(":")
        name = name.strip()
        if name == "lattice":
            continue
        if name == "at":
            k, x, y = ids.split()
            placed[int(k)] = (float(x), float(y))
            continue
        if name not in LABELS and name != "none":
            raise SystemExit(f"{path}:{n}: unknown label '{name}' (open, capped, cell_under_bee, none)")
        for k in map(int, ids.split()):
            if k in label_of:
                raise SystemExit(f"{path}:{n}: site {k} labelled twice")
            label_of[k] = name
    missing = [k for k in range(n_sites) if k not in label_of]
    if missing or max(label_of) >= n_sites:
        raise SystemExit(f"{path}: sites without a label {missing}, or ids beyond the {n_sites} sites")
    return label_of, placed


def marks(images_dir, out, label_files):
    images, annotations = [], []
    for image_id, label_file in enumerate(label_files, 1):
        name = Path(label_file).stem + ".jpg"
        lat = lattice_sites(Path(images_dir) / name, **read_lattice_line(label_file))
        label_of, placed = read_labels(label_file, len(lat["sites"]))
        in_view = np.array([label_of[k] in ("open", "capped") for k in range(len(lat["sites"]))])
        centre_on_walls(cv2.imread(str(Path(images_dir) / name), cv2.IMREAD_GRAYSCALE), lat, in_view, placed)
        kept = [(q, label_of[k]) for k, q in enumerate(lat["sites"]) if label_of[k] != "none" and 0 <= q["x"] < 1920 and 0 <= q["y"] < 1080]
        p = np.array([[q["x"], q["y"]] for q, _ in kept])
        d = np.hypot(p[:, None, 0] - p[None, :, 0], p[:, None, 1] - p[None, :, 1])
        np.fill_diagonal(d, 1e9)
        nearest = d.min(1)
        local = np.array([d[k][d[k] < 1.3 * nearest[k]].mean() for k in range(len(kept))])  # mean distance to lattice neighbours
        centre_dist = np.hypot(p[:, 0] - K[0, 2], p[:, 1] - K[1, 2])
        scale_um = 1000 * WORKER_SPACING_MM / float(np.median(local))
        print(f"{name}: {len(kept)} cells, lattice spacing {np.median(local):.1f} px ({scale_um:.1f} um/px; "
              f"{np.median(local[centre_dist < 350]):.1f} px near the optical centre, {np.median(local[centre_dist > 900]):.1f} px in the corners; "
              f"undistorted {lat['spacing_und_px']:.1f} px), {int(sum(q.get('centred', False) for q, _ in kept)) - len(placed)} centred on their walls, "
              f"{len(placed)} placed by eye")
        images.append(dict(id=image_id, file_name=name, width=1920, height=1080, scale_um_per_px=round(scale_um, 2), every_cell_marked=True))
        for (q, label), spacing in zip(kept, local):
            r = 0.45 * spacing
            annotations.append(dict(id=len(annotations) + 1, image_id=image_id, category_id=LABELS[label],
                                    bbox=[round(q["x"] - r, 1), round(q["y"] - r, 1), round(2 * r, 1), round(2 * r, 1)],
                                    area=round(4 * r * r, 1), iscrowd=0))
    categories = [dict(id=v, name=k if k != "open" and k != "capped" else k + "_cell") for k, v in LABELS.items()]
    with open(out, "w") as f:
        f.write('{"info": {"description": "Scanning Bee gantry tiles (MIT, Scanning Bee 2024): every cell of each tile marked, '
                'see README.md"},\n')
        f.write(' "images": [\n  ' + ",\n  ".join(json.dumps(i) for i in images) + "],\n")
        f.write(' "categories": ' + json.dumps(categories) + ",\n")
        f.write(' "annotations": [\n  ' + ",\n  ".join(json.dumps(a) for a in annotations) + "]}\n")


def crops(image_path, sites_json, prefix):
    image = cv2.imread(str(image_path), cv2.IMREAD_GRAYSCALE)
    lat = json.loads(Path(sites_json).read_text())
    vis = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    for k, q in enumerate(lat["sites"]):
        p = (int(round(q["x"])), int(round(q["y"])))
        cv2.circle(vis, p, 7, (0, 0, 255), -1)
        cv2.putText(vis, str(k), (p[0] + 8, p[1] - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.9, (0, 0, 0), 4)
        cv2.putText(vis, str(k), (p[0] + 8, p[1] - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.9, (0, 0, 255), 2)
    for n, (x0, y0) in enumerate([(0, 0), (900, 0), (0, 500), (900, 500)]):
        cv2.imwrite(f"{prefix}_q{n}.jpg", vis[y0:y0 + 580, x0:x0 + 1020])


def main(argv):
    if len(argv) >= 3 and argv[0] == "sites":
        words = [w[2:] if i % 2 == 0 and w.startswith("--") else w for i, w in enumerate(argv[3:])]
        options = lattice_options(words) if words else {}
        if options is None or any(not w.startswith("--") for w in argv[3::2]):
            raise SystemExit("sites options: --spacing PX [--angles FROM,TO,STEP] [--seeds I,J,...] | --vectors AX,AY,BX,BY")
        lat = lattice_sites(argv[1], **options)
        Path(argv[2]).write_text(json.dumps(lat, indent=1))
        # A wrong period or angle is not an error the fit sees: look at the crops before labelling.
        print(f"{len(lat['sites'])} sites, undistorted spacing {lat['spacing_und_px']:.1f} px, "
              f"{lat['cells_agreeing']} dark cells on the lattice")
    elif len(argv) == 4 and argv[0] == "crops":
        crops(*argv[1:])
    elif len(argv) >= 4 and argv[0] == "marks":
        marks(argv[1], argv[2], argv[3:])
    else:
        raise SystemExit(__doc__)


if __name__ == "__main__":
    main(sys.argv[1:])
