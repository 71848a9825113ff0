//! The `/terrain` message: the ground under the path as a Foxglove triangle mesh.
//!
//! One `foxglove.SceneUpdate` per run with one entity `terrain` in the `world` frame: a grid of
//! vertices over the bounding box of the path of `G` plus [`MARGIN`], square cells of a "round"
//! spacing (`{1, 2, 2.5, 5} · 10^k` m, at least [`MIN_SPACING`]) so that the coordinates print
//! short, at most [`MAX_VERTICES_PER_SIDE`] vertices along each axis, vertex `z` the terrain
//! height there, two triangles per cell and per-vertex colours by height. Flat ground is one quad
//! (two triangles) at `z = 0` in one colour.

use foxglove::messages::{
    Color, KeyValuePair, Point3, Pose, Quaternion, SceneUpdate, TriangleListPrimitive, Vector3,
};
use naxle_core::Terrain;

use crate::messages::fox_entity;

/// Margin around the path's bounding box [m].
pub(crate) const MARGIN: f64 = 1.0;
/// Smallest vertex spacing [m].
pub(crate) const MIN_SPACING: f64 = 0.02;
/// Most vertices along each axis.
pub(crate) const MAX_VERTICES_PER_SIDE: usize = 120;
/// Coordinates beyond this [m] are clamped (keeps the grid arithmetic exact and finite).
const COORDINATE_LIMIT: f64 = 1e9;
/// Vertex coordinates are `n · units / UNITS_PER_M`, `units` an integer (exactly rounded).
const UNITS_PER_M: f64 = 200.0;

/// The bounding box of the path of `G`, built sample by sample (non-finite positions skipped).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct PathBounds {
    /// `[x_min, y_min, x_max, y_max]`, `None` until a finite position was added.
    pub bounds: Option<[f64; 4]>,
}

impl PathBounds {
    pub fn new() -> PathBounds {
        PathBounds { bounds: None }
    }

    /// Adds the position `(x, y)` of one sample.
    pub fn add(&mut self, x: f64, y: f64) {
        if !(x.is_finite() && y.is_finite()) {
            return;
        }
        let (x, y) = (
            x.clamp(-COORDINATE_LIMIT, COORDINATE_LIMIT),
            y.clamp(-COORDINATE_LIMIT, COORDINATE_LIMIT),
        );
        self.bounds = Some(match self.bounds {
            None => [x, y, x, y],
            Some([x0, y0, x1, y1]) => [x0.min(x), y0.min(y), x1.max(x), y1.max(y)],
        });
    }
}

/// The vertex grid: `n_x × n_y` vertices at `(n · units / UNITS_PER_M)` for `n` in
/// `lo[0]..lo[0] + counts[0]` along `x` (and likewise along `y`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct MeshGrid {
    /// The spacing in `1 / UNITS_PER_M` m.
    pub units: u64,
    /// First index along `x` and `y`.
    pub lo: [i64; 2],
    /// Vertices along `x` and `y` (each ≥ 2).
    pub counts: [usize; 2],
}

impl MeshGrid {
    /// The grid covering `bounds` (the origin when `None`) plus the margin.
    pub fn covering(bounds: Option<[f64; 4]>) -> MeshGrid {
        let [x0, y0, x1, y1] = bounds.unwrap_or([0.0; 4]);
        let lo = [x0 - MARGIN, y0 - MARGIN];
        let hi = [x1 + MARGIN, y1 + MARGIN];
        let span = |units: u64, k: usize| -> (i64, i64) {
            let step = units as f64 / UNITS_PER_M;
            ((lo[k] / step).floor() as i64, (hi[k] / step).ceil() as i64)
        };
        // Round spacings {2, 2.5, 5, 10} · decade, from 0.02 m up.
        let mut decade: u64 = 2; // 0.01 m in units
        let mut units = (MIN_SPACING * UNITS_PER_M) as u64;
        'search: for _ in 0..16 {
            for m in [decade * 2, decade * 5 / 2, decade * 5, decade * 10] {
                units = m;
                let fits = (0..2).all(|k| {
                    let (a, b) = span(m, k);
                    b - a < MAX_VERTICES_PER_SIDE as i64
                });
                if fits {
                    break 'search;
                }
            }
            decade *= 10;
        }
        let mut out = MeshGrid {
            units,
            lo: [0; 2],
            counts: [2; 2],
        };
        for k in 0..2 {
            let (a, b) = span(units, k);
            out.lo[k] = a;
            out.counts[k] = ((b - a + 1).max(2) as usize).min(MAX_VERTICES_PER_SIDE);
        }
        out
    }

    /// The spacing [m].
    pub fn spacing(&self) -> f64 {
        self.units as f64 / UNITS_PER_M
    }

    /// Coordinate of vertex `i` along axis `k` (0: x, 1: y) [m], exactly rounded.
    pub fn coordinate(&self, k: usize, i: usize) -> f64 {
        ((self.lo[k] + i as i64) as f64 * self.units as f64) / UNITS_PER_M
    }
}

/// A colour with components rounded to 1/100.
fn color(rgb: [f64; 3]) -> Color {
    let c = |x: f64| (x.clamp(0.0, 1.0) * 100.0).round() / 100.0;
    Color {
        r: c(rgb[0]),
        g: c(rgb[1]),
        b: c(rgb[2]),
        a: 1.0,
    }
}

/// The colour of flat (or level) ground.
const LEVEL: [f64; 3] = [0.5, 0.52, 0.45];
/// The colour ramp from the lowest to the highest vertex.
const LOW: [f64; 3] = [0.28, 0.4, 0.26];
const HIGH: [f64; 3] = [0.86, 0.76, 0.55];

fn ramp(t: f64) -> Color {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    color([0, 1, 2].map(|k| LOW[k] + t * (HIGH[k] - LOW[k])))
}

fn point(x: f64, y: f64, z: f64) -> Point3 {
    Point3 { x, y, z }
}

/// The `/terrain` message of `terrain` over the path `bounds`, stamped `ns`.
pub(crate) fn terrain_update(terrain: &Terrain, bounds: Option<[f64; 4]>, ns: u64) -> SceneUpdate {
    let grid = MeshGrid::covering(bounds);
    let [nx, ny] = grid.counts;
    let mut points = Vec::new();
    let mut colors = Vec::new();
    let mut indices: Vec<u32> = Vec::new();
    if terrain.is_flat() {
        let (xa, xb) = (grid.coordinate(0, 0), grid.coordinate(0, nx - 1));
        let (ya, yb) = (grid.coordinate(1, 0), grid.coordinate(1, ny - 1));
        points = vec![
            point(xa, ya, 0.0),
            point(xb, ya, 0.0),
            point(xb, yb, 0.0),
            point(xa, yb, 0.0),
        ];
        indices = vec![0, 1, 2, 0, 2, 3];
    } else {
        let mut z = Vec::with_capacity(nx * ny);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for k in 0..ny {
            let y = grid.coordinate(1, k);
            for i in 0..nx {
                let x = grid.coordinate(0, i);
                let h = terrain.height(x, y);
                if h.is_finite() {
                    lo = lo.min(h);
                    hi = hi.max(h);
                }
                z.push(h);
                points.push(point(x, y, h));
            }
        }
        let range = hi - lo;
        if range.is_finite() && range > 1e-12 {
            colors = z.iter().map(|h| ramp((h - lo) / range)).collect();
        }
        indices.reserve(6 * (nx - 1) * (ny - 1));
        for k in 0..ny - 1 {
            for i in 0..nx - 1 {
                // Counter-clockwise seen from above.
                let v00 = (k * nx + i) as u32;
                let v10 = v00 + 1;
                let v01 = v00 + nx as u32;
                let v11 = v01 + 1;
                indices.extend_from_slice(&[v00, v10, v11, v00, v11, v01]);
            }
        }
    }
    let mut entity = fox_entity(ns, "terrain", "world", false);
    entity.metadata = vec![
        KeyValuePair {
            key: "spacing_m".into(),
            value: grid.spacing().to_string(),
        },
        KeyValuePair {
            key: "vertices".into(),
            value: format!("{nx}x{ny}"),
        },
    ];
    entity.triangles.push(TriangleListPrimitive {
        pose: Some(Pose {
            position: Some(Vector3::default()),
            orientation: Some(Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            }),
        }),
        points,
        color: Some(color(LEVEL)),
        colors,
        indices,
    });
    SceneUpdate {
        deletions: vec![],
        entities: vec![entity],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use naxle_core::TerrainConfig;
    use serde_json::{json, Value};

    fn json(update: SceneUpdate) -> Value {
        serde_json::to_value(update).unwrap()
    }

    fn waves() -> Terrain {
        Terrain::new(
            &[TerrainConfig::Waves {
                amplitude: 0.01,
                wavelength: 0.5,
                direction_deg: 30.0,
                phase: 0.2,
            }],
            None,
        )
        .unwrap()
    }

    #[test]
    fn grids_cover_the_path_within_bounds() {
        let cases: [Option<[f64; 4]>; 7] = [
            None,
            Some([0.0, 0.0, 0.0, 0.0]),
            Some([0.0, -0.01, 2.9, 0.01]),
            Some([-0.3, -7.0, 0.4, 0.2]),
            Some([-1e9, -1e9, 1e9, 1e9]),
            Some([123.456, -78.9, 5000.0, -78.8]),
            Some([0.1, 0.2, 0.1, 0.2]),
        ];
        for b in cases {
            let g = MeshGrid::covering(b);
            assert!(g.spacing() >= MIN_SPACING - 1e-15, "{b:?}: {g:?}");
            let [x0, y0, x1, y1] = b.unwrap_or([0.0; 4]);
            for (k, (lo, hi)) in [(x0, x1), (y0, y1)].into_iter().enumerate() {
                assert!(
                    g.counts[k] >= 2 && g.counts[k] <= MAX_VERTICES_PER_SIDE,
                    "{g:?}"
                );
                let (a, z) = (g.coordinate(k, 0), g.coordinate(k, g.counts[k] - 1));
                assert!(a <= lo - MARGIN && z >= hi + MARGIN, "{b:?}: {g:?}");
                // Not much more than needed: no more than one spacing beyond the margin.
                assert!(a > lo - MARGIN - g.spacing() - 1e-9, "{b:?}: {g:?}");
            }
        }
        // A short path gets the finest spacing.
        assert_eq!(MeshGrid::covering(None).spacing(), MIN_SPACING);
        // Coordinates are exact and print short.
        let g = MeshGrid::covering(Some([0.0, 0.0, 3.0, 0.0]));
        assert_eq!(g.spacing(), 0.05);
        assert!((0..g.counts[0]).all(|i| g.coordinate(0, i).to_string().len() <= 5));
    }

    #[test]
    fn the_mesh_samples_the_terrain() {
        let t = waves();
        let msg = json(terrain_update(&t, Some([0.0, 0.0, 1.5, 0.5]), 7));
        let e = &msg["entities"][0];
        assert_eq!(e["id"], "terrain");
        assert_eq!(e["frame_id"], "world");
        assert_eq!(e["frame_locked"], false);
        let tri = &e["triangles"][0];
        let points = tri["points"].as_array().unwrap();
        let g = MeshGrid::covering(Some([0.0, 0.0, 1.5, 0.5]));
        let [nx, ny] = g.counts;
        assert_eq!(points.len(), nx * ny);
        for p in points {
            let (x, y, z) = (
                p["x"].as_f64().unwrap(),
                p["y"].as_f64().unwrap(),
                p["z"].as_f64(),
            );
            assert_eq!(z, Some(t.height(x, y)));
        }
        let indices = tri["indices"].as_array().unwrap();
        assert_eq!(indices.len(), 6 * (nx - 1) * (ny - 1));
        assert!(indices
            .iter()
            .all(|i| (i.as_u64().unwrap() as usize) < points.len()));
        assert_eq!(tri["colors"].as_array().unwrap().len(), points.len());
        // Flat: one quad, one colour.
        let flat = json(terrain_update(&Terrain::flat(), None, 0));
        let tri = &flat["entities"][0]["triangles"][0];
        assert_eq!(tri["points"].as_array().unwrap().len(), 4);
        assert!(tri["points"]
            .as_array()
            .unwrap()
            .iter()
            .all(|p| p["z"] == 0.0));
        assert_eq!(tri["indices"], json!([0, 1, 2, 0, 2, 3]));
        assert!(tri["colors"].as_array().unwrap().is_empty());
    }

    #[test]
    fn the_largest_mesh_is_bounded() {
        let msg = json(terrain_update(&waves(), Some([-1e3, -1e3, 1e3, 1e3]), 0));
        let tri = &msg["entities"][0]["triangles"][0];
        let n = tri["points"].as_array().unwrap().len();
        assert!(
            n > 100 * 100 && n <= MAX_VERTICES_PER_SIDE * MAX_VERTICES_PER_SIDE,
            "{n}"
        );
        let bytes =
            prost::Message::encoded_len(&terrain_update(&waves(), Some([-1e3, -1e3, 1e3, 1e3]), 0));
        assert!(bytes < 3 << 20, "{bytes} bytes");
        // Non-finite positions are skipped; huge ones are clamped.
        let mut b = PathBounds::new();
        b.add(f64::NAN, 0.0);
        b.add(f64::INFINITY, 1.0);
        assert_eq!(b.bounds, None);
        b.add(1e300, -1e300);
        assert_eq!(b.bounds, Some([1e9, -1e9, 1e9, -1e9]));
        let msg = json(terrain_update(&waves(), b.bounds, 0));
        let points = msg["entities"][0]["triangles"][0]["points"]
            .as_array()
            .unwrap()
            .len();
        assert!(points <= MAX_VERTICES_PER_SIDE * MAX_VERTICES_PER_SIDE);
    }
}
