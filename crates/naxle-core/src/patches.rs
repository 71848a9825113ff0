//! Surface patches (friction zones): different surfaces in different places (`docs/terrain.md`,
//! "Surface patches").
//!
//! A [`World`](crate::World) has a base surface and a list of patches, each a surface over a
//! region of the ground plane: a rectangle (optionally rotated), a circle, a polygon, a
//! half-plane, or a grid of surface indices (a friction map). Later patches win where they
//! overlap. Each wheel takes the traction of the surface under its contact point.
//!
//! **Blending.** Across a region's boundary the contact quantities (forces, rolling moment, the
//! reported slips) blend over `blend` metres with the C¹ weight `w = s(1/2 − d/b)`, `s(t) =
//! 3t² − 2t³` clamped to `[0, 1]`, of the signed distance `d` to the boundary (negative inside),
//! centred on the boundary: the patch has full weight `blend/2` inside it and none `blend/2`
//! outside. Layers combine from the top: a patch of weight `w` over what lies below gives
//! `w F_patch + (1 − w) F_below`. The forces that do the work are the blended forces, so the
//! power balance holds as it does for one surface. `blend = 0` switches surfaces at the boundary
//! (a discontinuity of the right-hand side, crossed by step rejection).
//!
//! [`PatchConfig`] is the schema (`[[surface_patch]]` tables of a scenario file, the dicts of
//! Python's `patches=`); [`SurfacePatches`] is the validated list. Evaluation allocates nothing
//! and costs, per wheel, one bounding-box test per patch plus the contacts of the surfaces that
//! have weight there (one almost everywhere).

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::config::SurfaceConfig;
use crate::error::{invalid, NaxleError, Result};
use crate::traction::{Contact, Surface};

/// Most patches a world may have.
pub const MAX_PATCHES: usize = 1024;
/// Most vertices of a polygon region.
pub const MAX_POLYGON_POINTS: usize = 4096;
/// Most cells of a grid region (`n_x · n_y`).
pub const MAX_GRID_CELLS: usize = 1 << 22;
/// Most surfaces of a grid region.
pub const MAX_GRID_SURFACES: usize = 256;
/// The default blend width [m].
pub const DEFAULT_BLEND: f64 = 0.05;

/// Names of the region kinds, for messages and listings.
pub const REGION_KINDS: &[(&str, &str)] = &[
    (
        "rectangle",
        "corners = [x0, y0, x1, y1] (x1 > x0, y1 > y0), angle_deg (default 0: rotation about its centre, counter-clockwise)",
    ),
    ("circle", "center = [x, y], radius > 0"),
    (
        "polygon",
        "points = [[x, y], …]: at least 3 vertices of a simple polygon, either orientation",
    ),
    (
        "half_plane",
        "point = [x, y], normal = [nx, ny]: the side the normal points to",
    ),
    (
        "grid",
        "a friction map: origin = [x0, y0], spacing = [dx, dy], surfaces = [names or tables], index = rows along y of surface indices (-1: no patch)",
    ),
];

fn default_blend() -> f64 {
    DEFAULT_BLEND
}

/// One surface patch as written: `{surface = <preset name or table>, region = {...}, blend =
/// 0.05}`. A `grid` region names its own surfaces, so a grid patch has no `surface`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PatchConfig {
    /// The surface (a preset name or a table); not given for a `grid` region.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub surface: Option<SurfaceConfig>,
    /// Where it lies.
    pub region: RegionConfig,
    /// Width [m] over which the traction blends across the boundary (default 0.05; 0: a
    /// switch).
    #[serde(default = "default_blend")]
    pub blend: f64,
}

/// The region of a patch, tagged by `kind` ([`REGION_KINDS`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum RegionConfig {
    /// An axis-aligned rectangle, rotated by `angle_deg` about its centre.
    Rectangle {
        /// `[x0, y0, x1, y1]` [m], `x1 > x0`, `y1 > y0`: the corners before the rotation.
        corners: [f64; 4],
        /// Rotation about the centre, counter-clockwise [deg] (default 0).
        #[serde(default)]
        angle_deg: f64,
    },
    /// A disc.
    Circle {
        /// `[x, y]` [m].
        center: [f64; 2],
        /// Radius [m], > 0.
        radius: f64,
    },
    /// A simple polygon (either orientation; a repeated closing vertex is dropped).
    Polygon {
        /// The vertices `[[x, y], …]` [m], at least 3.
        points: Vec<[f64; 2]>,
    },
    /// The half-plane `(p − point) · normal ≥ 0`.
    HalfPlane {
        /// A point on the boundary line [m].
        point: [f64; 2],
        /// The normal, pointing into the patch (any non-zero length).
        normal: [f64; 2],
    },
    /// A friction map: `n_y` rows of `n_x` cells, cell `(k, i)` covering
    /// `[x0 + i dx, x0 + (i+1) dx] × [y0 + k dy, y0 + (k+1) dy]`, holding the index of its
    /// surface in `surfaces` (or −1: no patch there, what lies below shows through).
    Grid {
        /// `[x0, y0]` [m] (default `[0, 0]`): the corner of cell `(0, 0)`.
        #[serde(default)]
        origin: [f64; 2],
        /// `[dx, dy]` [m], both > 0.
        spacing: [f64; 2],
        /// The surfaces the cells name (preset names or tables).
        surfaces: Vec<SurfaceConfig>,
        /// `n_y` rows (along y) of `n_x` surface indices.
        index: Vec<Vec<i64>>,
    },
}

/// A validated region: its signed distance and bounding box.
#[derive(Clone, Debug, PartialEq)]
enum Region {
    Rectangle {
        center: [f64; 2],
        half: [f64; 2],
        cos: f64,
        sin: f64,
    },
    Circle {
        center: [f64; 2],
        radius: f64,
    },
    Polygon {
        points: Arc<[[f64; 2]]>,
    },
    HalfPlane {
        point: [f64; 2],
        normal: [f64; 2],
    },
    Grid(FrictionGrid),
}

/// A validated friction map.
#[derive(Clone, Debug, PartialEq)]
struct FrictionGrid {
    origin: [f64; 2],
    spacing: [f64; 2],
    nx: usize,
    ny: usize,
    /// Row-major cell surfaces, `cells[k * nx + i]`; `u16::MAX`: none.
    cells: Arc<[u16]>,
}

const NO_CELL: u16 = u16::MAX;

/// A validated patch.
#[derive(Clone, Debug, PartialEq)]
struct Patch {
    region: Region,
    /// Its surfaces (one; a grid's list).
    surfaces: Vec<Surface>,
    /// The world-wide index of `surfaces[0]` (0 is the base surface).
    first_index: usize,
    blend: f64,
}

/// The validated surface patches of a world (none by default).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SurfacePatches {
    patches: Vec<Patch>,
    /// The patches' bounding boxes `[x_min, y_min, x_max, y_max]` of the points where they have
    /// weight (infinite for a half-plane), kept apart: most points are outside most boxes.
    bboxes: Vec<[f64; 4]>,
    config: Vec<PatchConfig>,
    /// Labels of the world's surfaces by index: 0 the base, then each patch's.
    labels: Vec<String>,
}

/// The C¹ blend weight of signed distance `d` (negative inside) over width `b`.
#[inline(always)]
fn weight(d: f64, b: f64) -> f64 {
    if b == 0.0 {
        return if d <= 0.0 { 1.0 } else { 0.0 };
    }
    let t = (0.5 - d / b).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

fn finite(name: String, v: f64) -> Result<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(invalid(name, v, "must be finite"))
    }
}

fn point(name: &str, p: [f64; 2]) -> Result<[f64; 2]> {
    Ok([
        finite(format!("{name}[0]"), p[0])?,
        finite(format!("{name}[1]"), p[1])?,
    ])
}

/// A surface of a patch, errors named under `field` (an unknown preset names the field too).
fn patch_surface(config: &SurfaceConfig, field: &str) -> Result<Surface> {
    Surface::new(config).map_err(|e| match e {
        NaxleError::UnknownName {
            kind,
            name,
            allowed,
        } => invalid(
            field,
            name,
            format!("unknown {kind}; expected one of: {allowed}"),
        ),
        // `surface.v_eps` → `surface_patch[2].surface.v_eps`.
        other => other.renamed(|name| match name.strip_prefix("surface") {
            Some(rest) => format!("{field}{rest}"),
            None => format!("{field}.{name}"),
        }),
    })
}

/// A short label of a surface configuration: its preset name, or `table`.
pub(crate) fn label(config: &SurfaceConfig) -> String {
    match config {
        SurfaceConfig::Preset(name) => name.clone(),
        SurfaceConfig::Table(t) => t
            .preset
            .as_ref()
            .map_or_else(|| "table".to_owned(), |p| format!("{p} (modified)")),
    }
}

fn segments_cross(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    let orient = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
        let v = (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]);
        if v > 0.0 {
            1
        } else if v < 0.0 {
            -1
        } else {
            0
        }
    };
    let on = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
        r[0] >= p[0].min(q[0])
            && r[0] <= p[0].max(q[0])
            && r[1] >= p[1].min(q[1])
            && r[1] <= p[1].max(q[1])
    };
    let (o1, o2, o3, o4) = (
        orient(a, b, c),
        orient(a, b, d),
        orient(c, d, a),
        orient(c, d, b),
    );
    if o1 != o2 && o3 != o4 {
        return true;
    }
    (o1 == 0 && on(a, b, c))
        || (o2 == 0 && on(a, b, d))
        || (o3 == 0 && on(c, d, a))
        || (o4 == 0 && on(c, d, b))
}

fn polygon(field: &str, given: &[[f64; 2]]) -> Result<Vec<[f64; 2]>> {
    let name = format!("{field}.points");
    if given.len() > MAX_POLYGON_POINTS + 1 {
        return Err(invalid(
            name,
            format!("{} points", given.len()),
            format!("at most {MAX_POLYGON_POINTS} vertices"),
        ));
    }
    let mut pts = Vec::with_capacity(given.len());
    for (k, p) in given.iter().enumerate() {
        pts.push(point(&format!("{name}[{k}]"), *p)?);
    }
    if pts.len() > 3 && pts.first() == pts.last() {
        pts.pop();
    }
    if pts.len() < 3 {
        return Err(invalid(
            name,
            format!("{} points", pts.len()),
            "a polygon needs at least 3 vertices",
        ));
    }
    let n = pts.len();
    for k in 0..n {
        if pts[k] == pts[(k + 1) % n] {
            return Err(invalid(
                format!("{name}[{}]", (k + 1) % n),
                format!("{:?}", pts[(k + 1) % n]),
                "repeats the vertex before it: a degenerate polygon",
            ));
        }
    }
    let area2: f64 = (0..n)
        .map(|k| {
            let (a, b) = (pts[k], pts[(k + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum();
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in &pts {
        for a in 0..2 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    let encloses = area2.abs() > 1e-12 * extent * extent;
    if !encloses {
        return Err(invalid(
            name,
            format!("area {}", 0.5 * area2.abs()),
            "a degenerate polygon (its vertices are collinear): it must enclose an area",
        ));
    }
    // Simple: no two edges that do not share a vertex meet.
    for a in 0..n {
        for b in a + 2..n {
            if a == 0 && b == n - 1 {
                continue;
            }
            if segments_cross(pts[a], pts[(a + 1) % n], pts[b], pts[(b + 1) % n]) {
                return Err(invalid(
                    name,
                    format!("edges {a}–{} and {b}–{}", (a + 1) % n, (b + 1) % n),
                    "cross: the polygon must be simple (no self-intersections)",
                ));
            }
        }
    }
    Ok(pts)
}

impl Region {
    /// Validates a non-grid region.
    fn new(config: &RegionConfig, field: &str) -> Result<Region> {
        let f = |name: &str| format!("{field}.{name}");
        Ok(match config {
            RegionConfig::Rectangle { corners, angle_deg } => {
                let mut c = [0.0; 4];
                for (k, v) in corners.iter().enumerate() {
                    c[k] = finite(format!("{field}.corners[{k}]"), *v)?;
                }
                for (a, axis) in ["x", "y"].iter().enumerate() {
                    if c[2 + a] <= c[a] {
                        return Err(invalid(
                            format!("{field}.corners[{}]", 2 + a),
                            c[2 + a],
                            format!("{axis}1 must be > {axis}0 = {}", c[a]),
                        ));
                    }
                }
                let angle = finite(f("angle_deg"), *angle_deg)?.to_radians();
                Region::Rectangle {
                    center: [0.5 * (c[0] + c[2]), 0.5 * (c[1] + c[3])],
                    half: [0.5 * (c[2] - c[0]), 0.5 * (c[3] - c[1])],
                    cos: angle.cos(),
                    sin: angle.sin(),
                }
            }
            RegionConfig::Circle { center, radius } => {
                let center = point(&f("center"), *center)?;
                if !(radius.is_finite() && *radius > 0.0) {
                    return Err(invalid(f("radius"), radius, "must be finite and > 0"));
                }
                Region::Circle {
                    center,
                    radius: *radius,
                }
            }
            RegionConfig::Polygon { points } => Region::Polygon {
                points: polygon(field, points)?.into(),
            },
            RegionConfig::HalfPlane { point: p, normal } => {
                let p = point(&f("point"), *p)?;
                let n = point(&f("normal"), *normal)?;
                let len = n[0].hypot(n[1]);
                if !(len > 0.0 && len.is_finite()) {
                    return Err(invalid(
                        f("normal"),
                        format!("{n:?}"),
                        "must be a non-zero vector",
                    ));
                }
                Region::HalfPlane {
                    point: p,
                    normal: [n[0] / len, n[1] / len],
                }
            }
            RegionConfig::Grid { .. } => unreachable!("grids are validated by Patch::new"),
        })
    }

    /// Signed distance to the boundary (negative inside) of a non-grid region.
    #[inline]
    fn distance(&self, x: f64, y: f64) -> f64 {
        match self {
            Region::Rectangle {
                center,
                half,
                cos,
                sin,
            } => {
                let (dx, dy) = (x - center[0], y - center[1]);
                let u = (cos * dx + sin * dy).abs() - half[0];
                let v = (-sin * dx + cos * dy).abs() - half[1];
                if u <= 0.0 && v <= 0.0 {
                    u.max(v)
                } else {
                    let (u, v) = (u.max(0.0), v.max(0.0));
                    (u * u + v * v).sqrt()
                }
            }
            Region::Circle { center, radius } => {
                let (dx, dy) = (x - center[0], y - center[1]);
                (dx * dx + dy * dy).sqrt() - radius
            }
            Region::HalfPlane { point, normal } => {
                -((x - point[0]) * normal[0] + (y - point[1]) * normal[1])
            }
            Region::Polygon { points } => {
                let n = points.len();
                let mut d2 = f64::INFINITY;
                let mut inside = false;
                let mut j = n - 1;
                for i in 0..n {
                    let (a, b) = (points[j], points[i]);
                    let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
                    let (wx, wy) = (x - a[0], y - a[1]);
                    let t = ((wx * ex + wy * ey) / (ex * ex + ey * ey)).clamp(0.0, 1.0);
                    let (px, py) = (wx - ex * t, wy - ey * t);
                    d2 = d2.min(px * px + py * py);
                    if (a[1] > y) != (b[1] > y) && x < a[0] + (y - a[1]) * ex / ey {
                        inside = !inside;
                    }
                    j = i;
                }
                if inside {
                    -d2.sqrt()
                } else {
                    d2.sqrt()
                }
            }
            Region::Grid(_) => f64::INFINITY,
        }
    }

    /// `[x_min, y_min, x_max, y_max]` of the region grown by `margin`.
    fn bbox(&self, margin: f64) -> [f64; 4] {
        let inf = f64::INFINITY;
        let [x0, y0, x1, y1] = match self {
            Region::Rectangle {
                center,
                half,
                cos,
                sin,
            } => {
                let ex = half[0] * cos.abs() + half[1] * sin.abs();
                let ey = half[0] * sin.abs() + half[1] * cos.abs();
                [
                    center[0] - ex,
                    center[1] - ey,
                    center[0] + ex,
                    center[1] + ey,
                ]
            }
            Region::Circle { center, radius } => [
                center[0] - radius,
                center[1] - radius,
                center[0] + radius,
                center[1] + radius,
            ],
            Region::Polygon { points } => points.iter().fold([inf, inf, -inf, -inf], |b, p| {
                [
                    b[0].min(p[0]),
                    b[1].min(p[1]),
                    b[2].max(p[0]),
                    b[3].max(p[1]),
                ]
            }),
            Region::HalfPlane { .. } => return [-inf, -inf, inf, inf],
            Region::Grid(g) => [
                g.origin[0],
                g.origin[1],
                g.origin[0] + g.nx as f64 * g.spacing[0],
                g.origin[1] + g.ny as f64 * g.spacing[1],
            ],
        };
        [x0 - margin, y0 - margin, x1 + margin, y1 + margin]
    }
}

/// Along one axis of a grid: the cell containing `u` (in cell units) and the neighbour across
/// the nearer cell boundary, with the weight of the own cell (C¹ over `b` cells, `b ≤ 1`).
#[inline(always)]
fn grid_axis(u: f64, b: f64) -> (i64, i64, f64) {
    let i = u.floor();
    let f = u - i;
    let i = i as i64;
    let (other, dist) = if f < 0.5 {
        (i - 1, f)
    } else {
        (i + 1, 1.0 - f)
    };
    (i, other, weight(-dist, b))
}

impl FrictionGrid {
    /// The cell's surface (`None` outside the grid or in a −1 cell).
    #[inline(always)]
    fn cell(&self, i: i64, k: i64) -> Option<usize> {
        if i < 0 || k < 0 || i as usize >= self.nx || k as usize >= self.ny {
            return None;
        }
        match self.cells[k as usize * self.nx + i as usize] {
            NO_CELL => None,
            s => Some(s as usize),
        }
    }

    /// Up to four `(surface, weight)` pairs at `(x, y)`, blended over `blend` metres (at most one
    /// cell along each axis).
    #[inline]
    fn weights(&self, x: f64, y: f64, blend: f64) -> [(Option<usize>, f64); 4] {
        let u = (x - self.origin[0]) / self.spacing[0];
        let v = (y - self.origin[1]) / self.spacing[1];
        let (i, io, wi) = grid_axis(u, (blend / self.spacing[0]).min(1.0));
        let (k, ko, wk) = grid_axis(v, (blend / self.spacing[1]).min(1.0));
        let c = [
            self.cell(i, k),
            self.cell(io, k),
            self.cell(i, ko),
            self.cell(io, ko),
        ];
        // Where the neighbours along an axis hold the same surfaces, that axis blends nothing:
        // its weight is taken as 1, so a uniform stretch of cells has weight exactly 1 (the
        // weights are unchanged, the rounding is not). The neighbours change only where their
        // weight is 0, so this keeps the weights continuous.
        let wi = if c[0] == c[1] && c[2] == c[3] {
            1.0
        } else {
            wi
        };
        let wk = if c[0] == c[2] && c[1] == c[3] {
            1.0
        } else {
            wk
        };
        [
            (c[0], wi * wk),
            (c[1], (1.0 - wi) * wk),
            (c[2], wi * (1.0 - wk)),
            (c[3], (1.0 - wi) * (1.0 - wk)),
        ]
    }
}

impl Patch {
    fn new(config: &PatchConfig, field: &str, first_index: usize) -> Result<Patch> {
        let blend = config.blend;
        if !(blend.is_finite() && blend >= 0.0) {
            return Err(invalid(
                format!("{field}.blend"),
                blend,
                "must be finite and >= 0 (0: a switch at the boundary)",
            ));
        }
        let region_field = format!("{field}.region");
        let (region, surfaces) = match (&config.region, &config.surface) {
            (
                RegionConfig::Grid {
                    origin,
                    spacing,
                    surfaces,
                    index,
                },
                None,
            ) => {
                let f = |name: &str| format!("{region_field}.{name}");
                let origin = point(&f("origin"), *origin)?;
                for (a, s) in spacing.iter().enumerate() {
                    if !(s.is_finite() && *s > 0.0) {
                        return Err(invalid(
                            format!("{region_field}.spacing[{a}]"),
                            s,
                            "must be finite and > 0",
                        ));
                    }
                }
                if surfaces.is_empty() || surfaces.len() > MAX_GRID_SURFACES {
                    return Err(invalid(
                        f("surfaces"),
                        format!("{} surfaces", surfaces.len()),
                        format!("give 1 to {MAX_GRID_SURFACES} surfaces"),
                    ));
                }
                let surfaces = surfaces
                    .iter()
                    .enumerate()
                    .map(|(k, s)| patch_surface(s, &format!("{region_field}.surfaces[{k}]")))
                    .collect::<Result<Vec<_>>>()?;
                let ny = index.len();
                let nx = index.first().map_or(0, Vec::len);
                if nx == 0 || ny == 0 || nx.saturating_mul(ny) > MAX_GRID_CELLS {
                    return Err(invalid(
                        f("index"),
                        format!("{ny} rows of {nx}"),
                        format!(
                            "at least one row of at least one cell, at most {MAX_GRID_CELLS} cells"
                        ),
                    ));
                }
                let mut cells = Vec::with_capacity(nx * ny);
                for (k, row) in index.iter().enumerate() {
                    if row.len() != nx {
                        return Err(invalid(
                            format!("{region_field}.index[{k}]"),
                            format!("{} cells", row.len()),
                            format!("every row must have {nx} cells, as row 0 has"),
                        ));
                    }
                    for (i, &s) in row.iter().enumerate() {
                        if s == -1 {
                            cells.push(NO_CELL);
                        } else if s >= 0 && (s as usize) < surfaces.len() {
                            cells.push(s as u16);
                        } else {
                            return Err(invalid(
                                format!("{region_field}.index[{k}][{i}]"),
                                s,
                                format!(
                                    "must be a surface index 0..{} or -1 (no patch)",
                                    surfaces.len()
                                ),
                            ));
                        }
                    }
                }
                let grid = FrictionGrid {
                    origin,
                    spacing: *spacing,
                    nx,
                    ny,
                    cells: cells.into(),
                };
                (Region::Grid(grid), surfaces)
            }
            (RegionConfig::Grid { .. }, Some(_)) => {
                return Err(invalid(
                    format!("{field}.surface"),
                    "a surface",
                    "a grid patch names its surfaces in region.surfaces: remove `surface`",
                ))
            }
            (region, Some(surface)) => (
                Region::new(region, &region_field)?,
                vec![patch_surface(surface, &format!("{field}.surface"))?],
            ),
            (_, None) => {
                return Err(invalid(
                    format!("{field}.surface"),
                    "(missing)",
                    "a patch needs a surface (a preset name or a table)",
                ))
            }
        };
        Ok(Patch {
            region,
            surfaces,
            first_index,
            blend,
        })
    }

    /// Calls `f(surface index within the patch, weight)` for each surface with weight > 0 at
    /// `(x, y)` (a point inside its bounding box); returns the patch's total weight there.
    #[inline(always)]
    fn weights(&self, x: f64, y: f64, mut f: impl FnMut(usize, f64)) -> f64 {
        match &self.region {
            Region::Grid(g) => {
                let mut total = 0.0;
                for (cell, w) in g.weights(x, y, self.blend) {
                    if let Some(s) = cell {
                        if w > 0.0 {
                            f(s, w);
                            total += w;
                        }
                    }
                }
                total
            }
            region => {
                let w = weight(region.distance(x, y), self.blend);
                if w > 0.0 {
                    f(0, w);
                }
                w
            }
        }
    }
}

impl SurfacePatches {
    /// No patches.
    pub fn none() -> SurfacePatches {
        SurfacePatches::default()
    }

    /// Validates a list of patches over `base` (the base surface, index 0 of the labels). Errors
    /// name the field as `{field}[k].…` (`surface_patch` in scenario files, `patches` in Python).
    pub fn new(configs: &[PatchConfig], base: &Surface, field: &str) -> Result<SurfacePatches> {
        if configs.len() > MAX_PATCHES {
            return Err(invalid(
                field,
                format!("{} patches", configs.len()),
                format!("at most {MAX_PATCHES} patches"),
            ));
        }
        let mut patches = Vec::with_capacity(configs.len());
        let mut labels = vec![label(base.config())];
        for (k, c) in configs.iter().enumerate() {
            let patch = Patch::new(c, &format!("{field}[{k}]"), labels.len())?;
            match &c.region {
                RegionConfig::Grid { surfaces, .. } => labels.extend(surfaces.iter().map(label)),
                _ => labels.extend(c.surface.iter().map(label)),
            }
            patches.push(patch);
        }
        Ok(SurfacePatches {
            bboxes: patches
                .iter()
                .map(|p| p.region.bbox(0.5 * p.blend))
                .collect(),
            patches,
            config: configs.to_vec(),
            labels,
        })
    }

    /// Patches from their JSON form (a list of patch objects, or one object); errors name
    /// `{field}[k]…`.
    pub fn from_json_value(
        value: &serde_json::Value,
        base: &Surface,
        field: &str,
    ) -> Result<SurfacePatches> {
        let items = match value {
            serde_json::Value::Array(items) => items.as_slice(),
            serde_json::Value::Null => &[],
            other => std::slice::from_ref(other),
        };
        if items.len() > MAX_PATCHES {
            return Err(invalid(
                field,
                format!("{} patches", items.len()),
                format!("at most {MAX_PATCHES} patches"),
            ));
        }
        let configs = items
            .iter()
            .enumerate()
            .map(|(k, item)| {
                crate::config::from_json::<PatchConfig>(item, field, &format!("{field}[{k}]"))
            })
            .collect::<Result<Vec<_>>>()?;
        SurfacePatches::new(&configs, base, field)
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.patches.is_empty()
    }

    /// How many patches there are.
    pub fn len(&self) -> usize {
        self.patches.len()
    }

    /// The configurations, as given.
    pub fn config(&self) -> &[PatchConfig] {
        &self.config
    }

    /// Labels of the surfaces by index (the `surface` wheel output): 0 the base surface given to
    /// [`SurfacePatches::new`], then each patch's surfaces in order (a preset name, `table`, or
    /// `<preset> (modified)`); empty for [`SurfacePatches::none`]. A world's labels, whatever
    /// its patches: [`crate::World::surface_labels`].
    pub fn surface_labels(&self) -> &[String] {
        &self.labels
    }

    /// The blend weight of each surface at `(x, y)`: pairs `(surface index, weight)` (index as in
    /// [`SurfacePatches::surface_labels`]) with weight > 0, summing to 1, topmost first.
    pub fn weights_at(&self, x: f64, y: f64) -> Vec<(usize, f64)> {
        let mut out = Vec::new();
        let mut remaining = 1.0;
        for (p, b) in self.patches.iter().zip(&self.bboxes).rev() {
            if !inside(b, x, y) {
                continue;
            }
            let r = remaining;
            let total = p.weights(x, y, |s, w| out.push((p.first_index + s, r * w)));
            remaining *= 1.0 - total;
            if remaining <= 0.0 {
                return out;
            }
        }
        out.push((0, remaining));
        out
    }

    /// The contact of a wheel whose contact point is at `(x, y)`: the blend of the contacts
    /// `contact(surface)` of the surfaces there, over `base`; and the index of the surface of
    /// largest weight. A point with one surface of full weight gets that surface's contact as it
    /// is. Allocates nothing.
    #[inline(always)]
    pub(crate) fn contact<C: Blend>(
        &self,
        base: &Surface,
        x: f64,
        y: f64,
        contact: impl Fn(&Surface) -> C,
    ) -> (C, usize) {
        let mut acc = C::default();
        let mut remaining = 1.0;
        let (mut best, mut best_w) = (0, 0.0);
        for (p, b) in self.patches.iter().zip(&self.bboxes).rev() {
            if !inside(b, x, y) {
                continue;
            }
            let r = remaining;
            let total = p.weights(x, y, |s, w| {
                let c = r * w;
                if c == 1.0 {
                    // One surface of full weight: its contact as it is.
                    acc = contact(&p.surfaces[s]);
                } else {
                    let k = contact(&p.surfaces[s]);
                    acc.add_scaled(&k, c);
                }
                if c > best_w {
                    (best, best_w) = (p.first_index + s, c);
                }
            });
            remaining *= 1.0 - total;
            if remaining <= 0.0 {
                return (acc, best);
            }
        }
        if remaining == 1.0 {
            return (contact(base), 0);
        }
        acc.add_scaled(&contact(base), remaining);
        if remaining > best_w {
            best = 0;
        }
        (acc, best)
    }
}

/// Reads a patches file: TOML `[[surface_patch]]` tables, or JSON (a list of patch objects, or an
/// object with a `surface_patch` list), at most [`crate::config::MAX_CONFIG_FILE_BYTES`]. Errors
/// name the file and the field (`surface_patch[1].region.radius`); the patches are validated when
/// the scenario is built.
pub fn read_patches_file(path: &std::path::Path) -> Result<Vec<PatchConfig>> {
    crate::config::read_list_file(
        path,
        "surface_patch",
        crate::config::MAX_CONFIG_FILE_BYTES,
        "patches",
        "",
    )
}

/// Whether `(x, y)` lies in the box `[x_min, y_min, x_max, y_max]` (false for NaN).
#[inline(always)]
fn inside(b: &[f64; 4], x: f64, y: f64) -> bool {
    x >= b[0] && x <= b[2] && y >= b[1] && y <= b[3]
}

/// What the surfaces under a contact point blend: a [`Contact`], or one with its partial
/// derivatives (the analytic Jacobians), every entry weighted alike.
pub(crate) trait Blend: Default {
    /// `self += c · k`.
    fn add_scaled(&mut self, k: &Self, c: f64);
}

impl Blend for Contact {
    #[inline(always)]
    fn add_scaled(&mut self, k: &Contact, c: f64) {
        self.slip_ratio += c * k.slip_ratio;
        self.slip_angle += c * k.slip_angle;
        self.force_x += c * k.force_x;
        self.force_y += c * k.force_y;
        self.rolling_moment += c * k.rolling_moment;
    }
}

impl Blend for crate::traction::ContactPartials {
    #[inline(always)]
    fn add_scaled(&mut self, k: &Self, c: f64) {
        self.contact.add_scaled(&k.contact, c);
        for (a, b) in self.d.iter_mut().flatten().zip(k.d.iter().flatten()) {
            *a += c * b;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn region(v: serde_json::Value) -> Region {
        let c: RegionConfig = serde_json::from_value(v).unwrap();
        Region::new(&c, "r").unwrap()
    }

    #[test]
    fn signed_distances() {
        let r = region(serde_json::json!({"kind": "rectangle", "corners": [0.0, 0.0, 2.0, 1.0]}));
        assert!((r.distance(1.0, 0.5) + 0.5).abs() < 1e-15);
        assert!((r.distance(3.0, 0.5) - 1.0).abs() < 1e-15);
        assert!((r.distance(3.0, 2.0) - 2f64.sqrt()).abs() < 1e-15);
        // Rotated by 90° about its centre (1, 0.5): now 1 wide, 2 tall.
        let r = region(
            serde_json::json!({"kind": "rectangle", "corners": [0.0, 0.0, 2.0, 1.0], "angle_deg": 90.0}),
        );
        assert!((r.distance(1.0, 1.4) + 0.1).abs() < 1e-12);
        assert!((r.distance(1.6, 0.5) - 0.1).abs() < 1e-12);
        let c = region(serde_json::json!({"kind": "circle", "center": [1.0, 1.0], "radius": 0.5}));
        assert!((c.distance(1.0, 2.0) - 0.5).abs() < 1e-15);
        let h = region(
            serde_json::json!({"kind": "half_plane", "point": [1.0, 0.0], "normal": [0.0, 2.0]}),
        );
        assert_eq!(h.distance(5.0, 0.25), -0.25);
        assert_eq!(h.distance(5.0, -0.5), 0.5);
        // An L-shaped polygon, clockwise.
        let l = region(serde_json::json!({"kind": "polygon",
            "points": [[0.0, 0.0], [0.0, 2.0], [1.0, 2.0], [1.0, 1.0], [2.0, 1.0], [2.0, 0.0]]}));
        assert!((l.distance(0.5, 1.5) + 0.5).abs() < 1e-15);
        assert!((l.distance(1.5, 1.5) - 0.5).abs() < 1e-15);
        assert!((l.distance(1.5, 0.9) + 0.1).abs() < 1e-15);
        assert!((l.distance(3.0, 0.5) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn the_weight_is_c1_and_centred() {
        let b = 0.2;
        assert_eq!(weight(-0.1, b), 1.0);
        assert_eq!(weight(0.1, b), 0.0);
        assert_eq!(weight(0.0, b), 0.5);
        let h = 1e-7;
        for d in [-0.1, 0.1] {
            // The slope vanishes at both ends of the blend.
            assert!((weight(d + h, b) - weight(d - h, b)).abs() < 1e-12);
        }
        assert_eq!(weight(0.0, 0.0), 1.0);
        assert_eq!(weight(1e-300, 0.0), 0.0);
    }
}
