//! The surface patches in `/scene`: each patch of the world a flat, semi-transparent fill lying
//! [`LIFT`] above the ground, coloured by its surface ([`surface_color`]), with an outline for
//! the regions that are not grids (`docs/recording.md`, "Surface patches").
//!
//! One entity `patch_<k>` per patch, in the `world` frame, not frame-locked, no lifetime:
//! a `TriangleListPrimitive` per surface the patch draws (one; a grid's, one per surface its
//! cells name) and, but for a grid, a `LinePrimitive` (a line list) along its boundary.
//! Everything is clipped to one box per run ([`clip_box`]): the robot's start position
//! ± [`CLIP_MARGIN`], grown to hold every bounded patch (± 1 m), at most ± [`CLIP_LIMIT`] around
//! the start; a half-plane fills the box. On terrain the fill follows `Terrain::height`: its
//! triangles are subdivided so that no edge is longer than [`TERRAIN_STEP`] (or longer, so that a
//! patch has at most [`MAX_PATCH_TRIANGLES`]). A grid draws one rectangle per run of equal cells
//! along a row, coarsened (every `f`-th cell, `f = 2, 3, …`) until it has at most
//! `MAX_PATCH_TRIANGLES / 2` of them.

use foxglove::messages::{
    line_primitive, Color, KeyValuePair, LinePrimitive, Point3, Pose, Quaternion, SceneEntity,
    TriangleListPrimitive, Vector3,
};
use naxle_core::patches::{PatchConfig, RegionConfig, SurfacePatches};
use naxle_core::Terrain;

use crate::messages::fox_entity;

/// Height of a fill above the ground [m] (its outline lies twice as high).
pub(crate) const LIFT: f64 = 0.005;
/// Half-width of the box around the start position every patch is clipped to [m].
pub(crate) const CLIP_MARGIN: f64 = 20.0;
/// The clip box never reaches farther than this from the start position [m].
pub(crate) const CLIP_LIMIT: f64 = 500.0;
/// Margin around a bounded patch inside the clip box [m].
const BOUNDED_MARGIN: f64 = 1.0;
/// Longest edge of a fill's triangles on terrain [m] (unless the patch would exceed
/// [`MAX_PATCH_TRIANGLES`]).
pub(crate) const TERRAIN_STEP: f64 = 0.1;
/// Most triangles of one patch (beyond, grids are coarsened and the terrain step grown; a
/// polygon's own triangulation, at most 4094 triangles, is never cut).
pub(crate) const MAX_PATCH_TRIANGLES: usize = 65_536;
/// Vertices of the polygon that draws a circle.
pub(crate) const CIRCLE_SEGMENTS: usize = 64;
/// Opacity of the fills.
pub(crate) const FILL_ALPHA: f64 = 0.45;

type P = [f64; 2];

/// The colour of the surface labelled `label` (`SurfacePatches::surface_labels`): `ice` pale
/// blue, `loose_gravel` brown-grey, `dry_asphalt` dark grey, `wet_asphalt` dark blue-grey; a
/// modified preset (`<preset> (modified)`) its preset's colour shifted towards the colour of its
/// label's hash; any other label the colour of its hash (FNV-1a → a hue). Stable from run to run.
pub(crate) fn surface_color(label: &str) -> [f64; 3] {
    let named = |name: &str| -> Option<[f64; 3]> {
        Some(match name {
            "ice" => [0.72, 0.88, 1.0],
            "loose_gravel" => [0.6, 0.53, 0.44],
            "dry_asphalt" => [0.24, 0.24, 0.26],
            "wet_asphalt" => [0.17, 0.22, 0.32],
            _ => return None,
        })
    };
    let hashed = hash_color(label);
    if let Some(c) = named(label) {
        return c;
    }
    match label.strip_suffix(" (modified)").and_then(named) {
        Some(c) => [0, 1, 2].map(|k| 0.7 * c[k] + 0.3 * hashed[k]),
        None => hashed,
    }
}

/// A colour from the FNV-1a hash of `label`: its hue, saturation 0.55, value 0.85.
fn hash_color(label: &str) -> [f64; 3] {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in label.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    let hue = (h % 360) as f64 / 60.0;
    let (s, v) = (0.55, 0.85);
    let c = v * s;
    let x = c * (1.0 - (hue % 2.0 - 1.0).abs());
    let m = v - c;
    let [r, g, b] = match hue as u32 {
        0 => [c, x, 0.0],
        1 => [x, c, 0.0],
        2 => [0.0, c, x],
        3 => [0.0, x, c],
        4 => [x, 0.0, c],
        _ => [c, 0.0, x],
    };
    [r + m, g + m, b + m]
}

/// A colour with components rounded to 1/100.
fn color(rgb: [f64; 3], a: f64) -> Color {
    let c = |x: f64| (x.clamp(0.0, 1.0) * 100.0).round() / 100.0;
    Color {
        r: c(rgb[0]),
        g: c(rgb[1]),
        b: c(rgb[2]),
        a,
    }
}

/// The bounding box `[x0, y0, x1, y1]` of a region (`None` for a half-plane, or a region that
/// is not finite).
fn region_bbox(region: &RegionConfig) -> Option<[f64; 4]> {
    let b = match region {
        RegionConfig::HalfPlane { .. } => return None,
        RegionConfig::Grid {
            origin,
            spacing,
            index,
            ..
        } => {
            let nx = index.first().map_or(0, Vec::len) as f64;
            let ny = index.len() as f64;
            [
                origin[0],
                origin[1],
                origin[0] + nx * spacing[0],
                origin[1] + ny * spacing[1],
            ]
        }
        other => outline_polygon(other).iter().fold(
            [
                f64::INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::NEG_INFINITY,
            ],
            |b, p| {
                [
                    b[0].min(p[0]),
                    b[1].min(p[1]),
                    b[2].max(p[0]),
                    b[3].max(p[1]),
                ]
            },
        ),
    };
    b.iter().all(|x| x.is_finite()).then_some(b)
}

/// The box `[x0, y0, x1, y1]` every patch of a run is clipped to: `start` ± [`CLIP_MARGIN`],
/// grown to hold each bounded patch plus 1 m, cut to `start` ± [`CLIP_LIMIT`].
pub(crate) fn clip_box(patches: &SurfacePatches, start: P) -> [f64; 4] {
    let start = if start.iter().all(|x| x.is_finite()) {
        start.map(|x| x.clamp(-1e9, 1e9))
    } else {
        [0.0, 0.0]
    };
    let mut b = [
        start[0] - CLIP_MARGIN,
        start[1] - CLIP_MARGIN,
        start[0] + CLIP_MARGIN,
        start[1] + CLIP_MARGIN,
    ];
    for p in patches.config() {
        if let Some(r) = region_bbox(&p.region) {
            b = [
                b[0].min(r[0] - BOUNDED_MARGIN),
                b[1].min(r[1] - BOUNDED_MARGIN),
                b[2].max(r[2] + BOUNDED_MARGIN),
                b[3].max(r[3] + BOUNDED_MARGIN),
            ];
        }
    }
    [
        b[0].max(start[0] - CLIP_LIMIT),
        b[1].max(start[1] - CLIP_LIMIT),
        b[2].min(start[0] + CLIP_LIMIT),
        b[3].min(start[1] + CLIP_LIMIT),
    ]
}

/// The boundary of a region that is not a grid or a half-plane, counter-clockwise.
fn outline_polygon(region: &RegionConfig) -> Vec<P> {
    let mut pts = match region {
        RegionConfig::Rectangle { corners, angle_deg } if *angle_deg == 0.0 => {
            let [x0, y0, x1, y1] = *corners;
            vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]]
        }
        RegionConfig::Rectangle { corners, angle_deg } => {
            let c = [
                0.5 * (corners[0] + corners[2]),
                0.5 * (corners[1] + corners[3]),
            ];
            let h = [
                0.5 * (corners[2] - corners[0]),
                0.5 * (corners[3] - corners[1]),
            ];
            let (sin, cos) = angle_deg.to_radians().sin_cos();
            [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]]
                .iter()
                .map(|s: &P| {
                    let (u, v) = (s[0] * h[0], s[1] * h[1]);
                    [c[0] + cos * u - sin * v, c[1] + sin * u + cos * v]
                })
                .collect()
        }
        RegionConfig::Circle { center, radius } => (0..CIRCLE_SEGMENTS)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / CIRCLE_SEGMENTS as f64;
                [center[0] + radius * a.cos(), center[1] + radius * a.sin()]
            })
            .collect(),
        RegionConfig::Polygon { points } => {
            let mut p = points.clone();
            if p.len() > 3 && p.first() == p.last() {
                p.pop();
            }
            p
        }
        RegionConfig::HalfPlane { .. } | RegionConfig::Grid { .. } => Vec::new(),
    };
    if signed_area(&pts) < 0.0 {
        pts.reverse();
    }
    pts
}

fn signed_area(p: &[P]) -> f64 {
    let n = p.len();
    0.5 * (0..n)
        .map(|k| {
            let (a, b) = (p[k], p[(k + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
}

/// Clips polygon `poly` to `d(p) ≥ 0` for an affine `d` (Sutherland–Hodgman).
fn clip_plane(poly: &[P], d: impl Fn(P) -> f64) -> Vec<P> {
    let n = poly.len();
    let mut out = Vec::with_capacity(n + 4);
    for k in 0..n {
        let (a, b) = (poly[k], poly[(k + 1) % n]);
        let (da, db) = (d(a), d(b));
        if da >= 0.0 {
            out.push(a);
        }
        if (da >= 0.0) != (db >= 0.0) {
            let t = da / (da - db);
            out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
        }
    }
    out
}

/// Clips `poly` to the box `[x0, y0, x1, y1]`.
fn clip_to_box(poly: &[P], b: [f64; 4]) -> Vec<P> {
    let p = clip_plane(poly, |p| p[0] - b[0]);
    let p = clip_plane(&p, |p| p[1] - b[1]);
    let p = clip_plane(&p, |p| b[2] - p[0]);
    clip_plane(&p, |p| b[3] - p[1])
}

fn cross(a: P, b: P, c: P) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// Triangles of a simple counter-clockwise polygon by ear clipping (collinear vertices are
/// dropped; a polygon left without an ear, a degenerate one, loses its current vertex).
fn triangulate(poly: &[P]) -> Vec<[usize; 3]> {
    let mut idx: Vec<usize> = (0..poly.len()).collect();
    let mut tris = Vec::with_capacity(poly.len().saturating_sub(2));
    let (mut i, mut tried) = (0usize, 0usize);
    while idx.len() > 3 {
        let m = idx.len();
        i %= m;
        let (a, b, c) = (idx[(i + m - 1) % m], idx[i], idx[(i + 1) % m]);
        let (pa, pb, pc) = (poly[a], poly[b], poly[c]);
        let turn = cross(pa, pb, pc);
        let ear = turn > 0.0
            && !idx.iter().any(|&k| {
                let p = poly[k];
                k != a
                    && k != b
                    && k != c
                    && p != pa
                    && p != pb
                    && p != pc
                    && cross(pa, pb, p) >= 0.0
                    && cross(pb, pc, p) >= 0.0
                    && cross(pc, pa, p) >= 0.0
            });
        if ear || turn == 0.0 || tried >= m {
            if turn > 0.0 {
                tris.push([a, b, c]);
            }
            idx.remove(i);
            tried = 0;
        } else {
            i += 1;
            tried += 1;
        }
    }
    if idx.len() == 3 && cross(poly[idx[0]], poly[idx[1]], poly[idx[2]]) > 0.0 {
        tris.push([idx[0], idx[1], idx[2]]);
    }
    tris
}

/// The triangles of a fill in the plane, `(points, triangles)`.
type Flat = (Vec<P>, Vec<[usize; 3]>);

/// Lifts a flat fill onto the terrain at `lift`: unchanged on flat ground; on terrain each
/// triangle split into `m²` (no edge longer than the step: [`TERRAIN_STEP`], grown until the
/// patch has at most `cap` triangles).
fn lift(fill: &Flat, terrain: &Terrain, cap: usize) -> (Vec<Point3>, Vec<u32>) {
    let (pts, tris) = fill;
    let z = |p: P| terrain.height(p[0], p[1]) + LIFT;
    if terrain.is_flat() {
        let points = pts.iter().map(|&p| point(p, z(p))).collect();
        let indices = tris.iter().flatten().map(|&k| k as u32).collect();
        return (points, indices);
    }
    let longest: Vec<f64> = tris
        .iter()
        .map(|t| {
            let d = |u: usize, v: usize| {
                (pts[t[u]][0] - pts[t[v]][0]).hypot(pts[t[u]][1] - pts[t[v]][1])
            };
            d(0, 1).max(d(1, 2)).max(d(2, 0))
        })
        .collect();
    let splits = |step: f64| -> Vec<usize> {
        longest
            .iter()
            .map(|l| ((l / step).ceil() as usize).clamp(1, 1 << 12))
            .collect()
    };
    let mut step = TERRAIN_STEP;
    let mut m = splits(step);
    for _ in 0..64 {
        let count: usize = m.iter().map(|k| k * k).sum();
        if count <= cap.max(tris.len()) {
            break;
        }
        step *= (count as f64 / cap as f64).sqrt() * 1.05;
        m = splits(step);
    }
    let mut points = Vec::new();
    let mut indices = Vec::new();
    for (t, &m) in tris.iter().zip(&m) {
        let (a, b, c) = (pts[t[0]], pts[t[1]], pts[t[2]]);
        let base = points.len() as u32;
        // Lattice point (i, j): a + i/m (b − a) + j/m (c − a), row by row in i.
        let mut row_start = Vec::with_capacity(m + 1);
        for i in 0..=m {
            row_start.push(points.len() as u32 - base);
            for j in 0..=m - i {
                let (u, v) = (i as f64 / m as f64, j as f64 / m as f64);
                let p = [
                    a[0] + u * (b[0] - a[0]) + v * (c[0] - a[0]),
                    a[1] + u * (b[1] - a[1]) + v * (c[1] - a[1]),
                ];
                points.push(point(p, z(p)));
            }
        }
        let at = |i: usize, j: usize| base + row_start[i] + j as u32;
        for i in 0..m {
            for j in 0..m - i {
                indices.extend_from_slice(&[at(i, j), at(i + 1, j), at(i, j + 1)]);
                if i + j + 1 < m {
                    indices.extend_from_slice(&[at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)]);
                }
            }
        }
    }
    (points, indices)
}

fn point(p: P, z: f64) -> Point3 {
    Point3 {
        x: p[0],
        y: p[1],
        z,
    }
}

fn identity() -> Option<Pose> {
    Some(Pose {
        position: Some(Vector3::default()),
        orientation: Some(Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }),
    })
}

/// Rectangles `[x0, y0, x1, y1]` of a grid's cells by surface (index into its `surfaces`):
/// one per run of equal cells along a row, every `f`-th cell (`f` the smallest that keeps
/// at most `max_rects` of them inside `clip`), clipped to `clip`.
fn grid_rects(
    origin: P,
    spacing: P,
    index: &[Vec<i64>],
    n_surfaces: usize,
    clip: [f64; 4],
    max_rects: usize,
) -> Vec<Vec<[f64; 4]>> {
    let ny = index.len();
    let nx = index.first().map_or(0, Vec::len);
    let mut f = 1usize;
    loop {
        let mut out = vec![Vec::new(); n_surfaces];
        let mut count = 0usize;
        let (cx, cy) = (nx.div_ceil(f), ny.div_ceil(f));
        let cell = |i: usize, k: usize| -> i64 {
            // The cell at the middle of the coarse cell (i, k).
            let (ii, kk) = ((i * f + f / 2).min(nx - 1), (k * f + f / 2).min(ny - 1));
            index[kk].get(ii).copied().unwrap_or(-1)
        };
        for k in 0..cy {
            let y0 = origin[1] + (k * f) as f64 * spacing[1];
            let y1 = origin[1] + ((k + 1) * f).min(ny) as f64 * spacing[1];
            let mut i = 0;
            while i < cx {
                let s = cell(i, k);
                let start = i;
                while i < cx && cell(i, k) == s {
                    i += 1;
                }
                if s < 0 || s as usize >= n_surfaces {
                    continue;
                }
                let x0 = origin[0] + (start * f) as f64 * spacing[0];
                let x1 = origin[0] + (i * f).min(nx) as f64 * spacing[0];
                let r = [
                    x0.max(clip[0]),
                    y0.max(clip[1]),
                    x1.min(clip[2]),
                    y1.min(clip[3]),
                ];
                if r[0] < r[2] && r[1] < r[3] {
                    out[s as usize].push(r);
                    count += 1;
                }
            }
        }
        if count <= max_rects || f >= nx.max(ny) {
            return out;
        }
        f += 1;
    }
}

/// The outline of a clipped region as segments: its edges but those along the clip box (and,
/// for a half-plane, those are all but its boundary line).
fn outline_segments(poly: &[P], clip: [f64; 4]) -> Vec<(P, P)> {
    let n = poly.len();
    let scale = clip.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    let eps = 1e-9 * scale;
    let on_box = |a: P, b: P| {
        [(0, 0), (1, 1), (0, 2), (1, 3)]
            .iter()
            .any(|&(axis, side)| {
                (a[axis] - clip[side]).abs() <= eps && (b[axis] - clip[side]).abs() <= eps
            })
    };
    (0..n)
        .map(|k| (poly[k], poly[(k + 1) % n]))
        .filter(|&(a, b)| a != b && !on_box(a, b))
        .collect()
}

/// The segments of an outline lifted onto the terrain at `2 · LIFT`, split every
/// [`TERRAIN_STEP`] on terrain (at most 4096 pieces per edge).
fn lift_segments(segments: &[(P, P)], terrain: &Terrain) -> Vec<Point3> {
    let z = |p: P| terrain.height(p[0], p[1]) + 2.0 * LIFT;
    let mut out = Vec::new();
    for &(a, b) in segments {
        let n = if terrain.is_flat() {
            1
        } else {
            (((b[0] - a[0]).hypot(b[1] - a[1]) / TERRAIN_STEP).ceil() as usize).clamp(1, 4096)
        };
        let at = |k: usize| {
            let t = k as f64 / n as f64;
            let p = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
            point(p, z(p))
        };
        for k in 0..n {
            out.push(at(k));
            out.push(at(k + 1));
        }
    }
    out
}

fn fill(points: Vec<Point3>, indices: Vec<u32>, label: &str) -> TriangleListPrimitive {
    TriangleListPrimitive {
        pose: identity(),
        points,
        color: Some(color(surface_color(label), FILL_ALPHA)),
        colors: vec![],
        indices,
    }
}

/// The entity `patch_<k>` of patch `config` whose first surface has index `first` in `labels`.
fn patch_entity(
    k: usize,
    config: &PatchConfig,
    first: usize,
    labels: &[String],
    terrain: &Terrain,
    clip: [f64; 4],
    ns: u64,
) -> SceneEntity {
    let label = |s: usize| labels.get(first + s).map_or("", String::as_str);
    let mut e = fox_entity(ns, &format!("patch_{k}"), "world", false);
    let kind = match &config.region {
        RegionConfig::Rectangle { .. } => "rectangle",
        RegionConfig::Circle { .. } => "circle",
        RegionConfig::Polygon { .. } => "polygon",
        RegionConfig::HalfPlane { .. } => "half_plane",
        RegionConfig::Grid { .. } => "grid",
    };
    let mut surfaces = Vec::new();
    match &config.region {
        RegionConfig::Grid {
            origin,
            spacing,
            surfaces: list,
            index,
        } => {
            let rects = grid_rects(
                *origin,
                *spacing,
                index,
                list.len(),
                clip,
                MAX_PATCH_TRIANGLES / 2,
            );
            let total: usize = rects.iter().map(Vec::len).sum::<usize>().max(1);
            for (s, rects) in rects.iter().enumerate() {
                surfaces.push(first + s);
                if rects.is_empty() {
                    continue;
                }
                let mut pts = Vec::with_capacity(4 * rects.len());
                let mut tris = Vec::with_capacity(2 * rects.len());
                for r in rects {
                    let b = pts.len();
                    pts.extend_from_slice(&[
                        [r[0], r[1]],
                        [r[2], r[1]],
                        [r[2], r[3]],
                        [r[0], r[3]],
                    ]);
                    tris.push([b, b + 1, b + 2]);
                    tris.push([b, b + 2, b + 3]);
                }
                // Each surface its share of the patch's triangles.
                let cap = MAX_PATCH_TRIANGLES * rects.len() / total;
                let (points, indices) = lift(&(pts, tris), terrain, cap);
                e.triangles.push(fill(points, indices, label(s)));
            }
        }
        region => {
            surfaces.push(first);
            let poly = match region {
                RegionConfig::HalfPlane { point, normal } => {
                    let corners = [
                        [clip[0], clip[1]],
                        [clip[2], clip[1]],
                        [clip[2], clip[3]],
                        [clip[0], clip[3]],
                    ];
                    let n = *normal;
                    clip_plane(&corners, |p| {
                        (p[0] - point[0]) * n[0] + (p[1] - point[1]) * n[1]
                    })
                }
                other => clip_to_box(&outline_polygon(other), clip),
            };
            if poly.len() >= 3 {
                let tris = triangulate(&poly);
                let segments = outline_segments(&poly, clip);
                let (points, indices) = lift(&(poly, tris), terrain, MAX_PATCH_TRIANGLES);
                e.triangles.push(fill(points, indices, label(0)));
                let rgb = surface_color(label(0)).map(|c| 0.6 * c);
                e.lines.push(LinePrimitive {
                    r#type: line_primitive::Type::LineList as i32,
                    pose: identity(),
                    thickness: 2.0,
                    scale_invariant: true,
                    points: lift_segments(&segments, terrain),
                    color: Some(color(rgb, 1.0)),
                    ..Default::default()
                });
            }
        }
    }
    let names: Vec<&str> = surfaces
        .iter()
        .map(|&s| labels.get(s).map_or("", String::as_str))
        .collect();
    e.metadata = vec![
        KeyValuePair {
            key: "kind".into(),
            value: kind.into(),
        },
        KeyValuePair {
            key: "surfaces".into(),
            value: serde_json::json!(surfaces).to_string(),
        },
        KeyValuePair {
            key: "surface_labels".into(),
            value: serde_json::json!(names).to_string(),
        },
    ];
    e
}

/// The entities of the patches of a run that starts at `start` (the first sample's `(x, y)`),
/// over `terrain`, stamped `ns`: one `patch_<k>` per patch, in order.
pub(crate) fn patch_entities(
    patches: &SurfacePatches,
    terrain: &Terrain,
    start: P,
    ns: u64,
) -> Vec<SceneEntity> {
    let clip = clip_box(patches, start);
    let labels = patches.surface_labels();
    let mut first = 1;
    patches
        .config()
        .iter()
        .enumerate()
        .map(|(k, c)| {
            let e = patch_entity(k, c, first, labels, terrain, clip, ns);
            first += match &c.region {
                RegionConfig::Grid { surfaces, .. } => surfaces.len(),
                _ => 1,
            };
            e
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ear_clipping_covers_an_l_shape() {
        // Clockwise L, made counter-clockwise.
        let mut l = vec![
            [0.0, 0.0],
            [0.0, 2.0],
            [1.0, 2.0],
            [1.0, 1.0],
            [2.0, 1.0],
            [2.0, 0.0],
        ];
        if signed_area(&l) < 0.0 {
            l.reverse();
        }
        let tris = triangulate(&l);
        assert_eq!(tris.len(), 4);
        let area: f64 = tris
            .iter()
            .map(|t| 0.5 * cross(l[t[0]], l[t[1]], l[t[2]]))
            .sum();
        assert!((area - 3.0).abs() < 1e-12, "{area}");
        assert!(tris.iter().all(|t| cross(l[t[0]], l[t[1]], l[t[2]]) > 0.0));
    }

    #[test]
    fn clipping_keeps_the_part_inside() {
        let square = [[-1.0, -1.0], [3.0, -1.0], [3.0, 3.0], [-1.0, 3.0]];
        let p = clip_to_box(&square, [0.0, 0.0, 2.0, 1.0]);
        assert!((signed_area(&p) - 2.0).abs() < 1e-12);
        let half = clip_plane(&square, |p| p[0] - 1.0);
        assert!((signed_area(&half) - 8.0).abs() < 1e-12);
    }

    #[test]
    fn colours_are_named_or_hashed_and_stable() {
        assert_eq!(surface_color("ice"), [0.72, 0.88, 1.0]);
        assert_ne!(surface_color("table"), surface_color("ice"));
        assert_eq!(surface_color("table"), surface_color("table"));
        let m = surface_color("ice (modified)");
        assert!(m[2] > m[0], "still bluish: {m:?}");
        for label in ["table", "x", "dry_asphalt (modified)", ""] {
            assert!(surface_color(label).iter().all(|c| (0.0..=1.0).contains(c)));
        }
    }

    fn patches(regions: Vec<RegionConfig>) -> SurfacePatches {
        let ice = naxle_core::SurfaceConfig::Preset("ice".into());
        let configs: Vec<PatchConfig> = regions
            .into_iter()
            .map(|region| PatchConfig {
                surface: match region {
                    RegionConfig::Grid { .. } => None,
                    _ => Some(ice.clone()),
                },
                region,
                blend: 0.05,
            })
            .collect();
        let base =
            naxle_core::Surface::new(&naxle_core::SurfaceConfig::Preset("loose_gravel".into()))
                .unwrap();
        SurfacePatches::new(&configs, &base, "surface_patch").unwrap()
    }

    #[test]
    fn the_clip_box_holds_bounded_patches_and_stops_at_the_limit() {
        let half = RegionConfig::HalfPlane {
            point: [0.0, 0.0],
            normal: [0.0, 1.0],
        };
        let b = clip_box(&patches(vec![half.clone()]), [1.0, 2.0]);
        assert_eq!(b, [-19.0, -18.0, 21.0, 22.0]);
        let far = RegionConfig::Circle {
            center: [100.0, 0.0],
            radius: 2.0,
        };
        let b = clip_box(&patches(vec![half.clone(), far]), [0.0, 0.0]);
        assert!((b[2] - 103.0).abs() < 1e-9 && b[0] == -20.0, "{b:?}");
        let huge = RegionConfig::Rectangle {
            corners: [-1e6, -1.0, 1e6, 1.0],
            angle_deg: 0.0,
        };
        let p = patches(vec![huge, half]);
        let b = clip_box(&p, [0.0, 0.0]);
        assert_eq!(b, [-CLIP_LIMIT, -20.0, CLIP_LIMIT, 20.0]);
        // The entities stay in the box, the half-plane on its side.
        let e = patch_entities(&p, &Terrain::flat(), [0.0, 0.0], 0);
        assert_eq!(e.len(), 2);
        for (k, e) in e.iter().enumerate() {
            for q in &e.triangles[0].points {
                assert!(q.x.abs() <= CLIP_LIMIT && q.y.abs() <= 20.0, "{q:?}");
                assert!(k == 0 || q.y >= 0.0, "{q:?}");
                assert_eq!(q.z, LIFT);
            }
        }
    }

    #[test]
    fn a_huge_grid_is_coarsened_within_the_cap() {
        let n = 1000;
        let index: Vec<Vec<i64>> = (0..n)
            .map(|k: u64| {
                // Pseudo-random cells, so that coarser samples still alternate.
                (0..n)
                    .map(|i: u64| {
                        (((i * 2_654_435_761) ^ (k * 40_503)).wrapping_mul(0x9e37_79b9) >> 13)
                            as i64
                            % 2
                    })
                    .collect()
            })
            .collect();
        let rects = grid_rects(
            [0.0, 0.0],
            [0.01, 0.01],
            &index,
            2,
            [-1e3, -1e3, 1e3, 1e3],
            32_768,
        );
        let count: usize = rects.iter().map(Vec::len).sum();
        assert!(count > 8_000 && count <= 32_768, "{count}");
        // Every rectangle lies in the grid.
        assert!(rects
            .iter()
            .flatten()
            .all(|r| r[0] >= 0.0 && r[1] >= 0.0 && r[2] <= 10.0 + 1e-9 && r[3] <= 10.0 + 1e-9));
        // A small one keeps every run: −1 cells draw nothing.
        let index = vec![vec![0, 0, 1, -1, 1], vec![-1, -1, -1, -1, -1]];
        let rects = grid_rects(
            [0.0, 0.0],
            [1.0, 1.0],
            &index,
            2,
            [-1e3, -1e3, 1e3, 1e3],
            100,
        );
        assert_eq!(rects[0], vec![[0.0, 0.0, 2.0, 1.0]]);
        assert_eq!(rects[1], vec![[2.0, 0.0, 3.0, 1.0], [4.0, 0.0, 5.0, 1.0]]);
    }

    #[test]
    fn the_subdivision_on_terrain_is_bounded() {
        let t = Terrain::new(
            &[naxle_core::TerrainConfig::Waves {
                amplitude: 0.01,
                wavelength: 0.5,
                direction_deg: 0.0,
                phase: 0.0,
            }],
            None,
        )
        .unwrap();
        let square: Flat = (
            vec![[0.0, 0.0], [1000.0, 0.0], [1000.0, 1000.0], [0.0, 1000.0]],
            vec![[0, 1, 2], [0, 2, 3]],
        );
        let (points, indices) = lift(&square, &t, MAX_PATCH_TRIANGLES);
        let n = indices.len() / 3;
        assert!(
            n > MAX_PATCH_TRIANGLES / 4 && n <= MAX_PATCH_TRIANGLES,
            "{n}"
        );
        assert!(indices.iter().all(|&k| (k as usize) < points.len()));
        for p in &points {
            assert!((p.z - t.height(p.x, p.y) - LIFT).abs() < 1e-12);
        }
        // A small one is split to the step.
        let small: Flat = (vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], vec![[0, 1, 2]]);
        let (_, indices) = lift(&small, &t, MAX_PATCH_TRIANGLES);
        assert_eq!(indices.len() / 3, 15 * 15);
    }
}
