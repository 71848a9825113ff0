//! The ground under the robot (MODEL.md v2 §3.1): a terrain `z = f(x, y)`, the sum of C¹
//! components (plane, waves, ridge, bump, grid height map), each giving its height and gradient.
//!
//! [`TerrainConfig`] is the file-format schema of one component (the `[[terrain]]` tables of a
//! scenario file, a dict in Python); [`Terrain`] is the validated, ready-to-evaluate terrain.
//! Evaluation allocates nothing and costs `O(components)` per point.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::error::{invalid, NaxleError, Result};

/// Most height samples a grid may hold (`n_x · n_y`), from a file or inline: 16 M (128 MiB of
/// `f64`).
pub const MAX_GRID_POINTS: usize = 1 << 24;

/// Most components a terrain may have.
pub const MAX_COMPONENTS: usize = 1024;

/// Names of the terrain kinds, for messages and listings.
pub const TERRAIN_KINDS: &[(&str, &str)] = &[
    ("flat", "the plane z = 0 (contributes nothing)"),
    (
        "plane",
        "h0 + sx x + sy y: slope = [sx, sy] (rise over run), height = h0 (default 0)",
    ),
    (
        "waves",
        "A sin(2π s/λ + φ0), s along direction_deg: amplitude, wavelength, direction_deg (0), phase (0)",
    ),
    (
        "ridge",
        "H cos²(π s/w) for |s| < w/2, s = x cos δ + y sin δ − p: position, width, height, direction_deg (0)",
    ),
    (
        "bump",
        "H (1 + cos(π d/ϱ))/2 for d < ϱ: center = [x0, y0], radius, height",
    ),
    (
        "grid",
        "a height map (bicubic Catmull–Rom): origin = [x0, y0], spacing = [dx, dy], heights (rows along y) or file (CSV or .npy)",
    ),
];

/// One terrain component as written in a scenario file or a Python dict (MODEL.md §3.1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TerrainConfig {
    /// The plane `z = 0`.
    Flat,
    /// `h_0 + s_x x + s_y y`.
    Plane {
        /// `[s_x, s_y]`, rise over run.
        slope: [f64; 2],
        /// `h_0` [m] (default 0).
        #[serde(default)]
        height: f64,
    },
    /// `A sin(2π s / λ + φ_0)`, `s = x cos δ + y sin δ`.
    Waves {
        /// `A` [m].
        amplitude: f64,
        /// `λ` [m], > 0.
        wavelength: f64,
        /// `δ` [deg] (default 0: waves along `x`).
        #[serde(default)]
        direction_deg: f64,
        /// `φ_0` [rad] (default 0).
        #[serde(default)]
        phase: f64,
    },
    /// A speed bump across the path: `H cos²(π s / w)` for `|s| < w/2`.
    Ridge {
        /// `p` [m]: where its crest crosses the `s` axis.
        position: f64,
        /// `w` [m], > 0: the full base width.
        width: f64,
        /// `H` [m].
        height: f64,
        /// `δ` [deg] (default 0: a ridge across the `x` axis).
        #[serde(default)]
        direction_deg: f64,
    },
    /// A round bump: `H (1 + cos(π d / ϱ)) / 2` for `d < ϱ`.
    Bump {
        /// `[x_0, y_0]` [m].
        center: [f64; 2],
        /// `ϱ` [m], > 0.
        radius: f64,
        /// `H` [m].
        height: f64,
    },
    /// A height map: `n_y` rows of `n_x` heights, row `k` at `y_0 + k Δy`, column `i` at
    /// `x_0 + i Δx`; exactly one of `heights` and `file`.
    Grid {
        /// `[x_0, y_0]` [m] (default `[0, 0]`).
        #[serde(default)]
        origin: [f64; 2],
        /// `[Δx, Δy]` [m], both > 0.
        spacing: [f64; 2],
        /// The heights inline (`n_y ≥ 2` rows of `n_x ≥ 2` values).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        heights: Option<Vec<Vec<f64>>>,
        /// A CSV (`n_y` lines of `n_x` numbers) or `.npy` (2-D, float) file; a relative path is
        /// relative to the scenario file.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        file: Option<String>,
    },
}

/// A validated height map (MODEL.md §3.1 `grid`).
#[derive(Clone, Debug, PartialEq)]
pub struct HeightGrid {
    /// `[x_0, y_0]`.
    pub origin: [f64; 2],
    /// `[Δx, Δy]`.
    pub spacing: [f64; 2],
    /// Columns `n_x` (along `x`).
    pub nx: usize,
    /// Rows `n_y` (along `y`).
    pub ny: usize,
    /// Row-major heights, `heights[k * nx + i]` at `(x_0 + i Δx, y_0 + k Δy)` (shared: cloning a
    /// terrain does not copy its grids).
    pub heights: Arc<[f64]>,
    /// `[1/Δx, 1/Δy]`.
    inv_spacing: [f64; 2],
}

#[derive(Clone, Debug, PartialEq)]
enum Component {
    Plane {
        sx: f64,
        sy: f64,
        h0: f64,
    },
    Waves {
        amplitude: f64,
        k: f64,
        dir: [f64; 2],
        phase: f64,
    },
    Ridge {
        position: f64,
        half_width: f64,
        k: f64,
        height: f64,
        dir: [f64; 2],
    },
    Bump {
        center: [f64; 2],
        radius: f64,
        height: f64,
    },
    Grid(HeightGrid),
}

/// A validated terrain `z = f(x, y)`: the sum of its components (none: flat ground).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Terrain {
    components: Vec<Component>,
    config: Vec<TerrainConfig>,
}

fn finite(name: String, v: f64) -> Result<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(invalid(name, v, "must be finite"))
    }
}

fn positive(name: String, v: f64) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(invalid(name, v, "must be finite and > 0"))
    }
}

fn direction(name: String, deg: f64) -> Result<[f64; 2]> {
    let d = finite(name, deg)?.to_radians();
    Ok([d.cos(), d.sin()])
}

impl Terrain {
    /// Flat ground, `f = 0`.
    pub fn flat() -> Terrain {
        Terrain::default()
    }

    /// Validates a list of components. Relative grid file paths are resolved against
    /// `base_dir` (the scenario file's folder; the working directory if `None`). Errors name the
    /// field as `terrain[k].field`.
    pub fn new(configs: &[TerrainConfig], base_dir: Option<&Path>) -> Result<Terrain> {
        if configs.len() > MAX_COMPONENTS {
            return Err(invalid(
                "terrain",
                format!("{} components", configs.len()),
                format!("at most {MAX_COMPONENTS} components"),
            ));
        }
        let mut components = Vec::with_capacity(configs.len());
        let mut stored = Vec::with_capacity(configs.len());
        for (k, c) in configs.iter().enumerate() {
            let f = |field: &str| format!("terrain[{k}].{field}");
            let comp = match c {
                TerrainConfig::Flat => None,
                TerrainConfig::Plane { slope, height } => Some(Component::Plane {
                    sx: finite(f("slope[0]"), slope[0])?,
                    sy: finite(f("slope[1]"), slope[1])?,
                    h0: finite(f("height"), *height)?,
                }),
                TerrainConfig::Waves {
                    amplitude,
                    wavelength,
                    direction_deg,
                    phase,
                } => Some(Component::Waves {
                    amplitude: finite(f("amplitude"), *amplitude)?,
                    k: 2.0 * PI / positive(f("wavelength"), *wavelength)?,
                    dir: direction(f("direction_deg"), *direction_deg)?,
                    phase: finite(f("phase"), *phase)?,
                }),
                TerrainConfig::Ridge {
                    position,
                    width,
                    height,
                    direction_deg,
                } => {
                    let w = positive(f("width"), *width)?;
                    Some(Component::Ridge {
                        position: finite(f("position"), *position)?,
                        half_width: 0.5 * w,
                        k: PI / w,
                        height: finite(f("height"), *height)?,
                        dir: direction(f("direction_deg"), *direction_deg)?,
                    })
                }
                TerrainConfig::Bump {
                    center,
                    radius,
                    height,
                } => Some(Component::Bump {
                    center: [
                        finite(f("center[0]"), center[0])?,
                        finite(f("center[1]"), center[1])?,
                    ],
                    radius: positive(f("radius"), *radius)?,
                    height: finite(f("height"), *height)?,
                }),
                TerrainConfig::Grid {
                    origin,
                    spacing,
                    heights,
                    file,
                } => {
                    let origin = [
                        finite(f("origin[0]"), origin[0])?,
                        finite(f("origin[1]"), origin[1])?,
                    ];
                    let spacing = [
                        positive(f("spacing[0]"), spacing[0])?,
                        positive(f("spacing[1]"), spacing[1])?,
                    ];
                    let (nx, ny, values) = match (heights, file) {
                        (Some(rows), None) => rows_to_grid(&f("heights"), rows)?,
                        (None, Some(path)) => {
                            let p = resolve(base_dir, path);
                            read_grid_file(&f("file"), &p)?
                        }
                        _ => {
                            return Err(invalid(
                                f("heights"),
                                if heights.is_some() {
                                    "given together with file"
                                } else {
                                    "(missing)"
                                },
                                "give exactly one of heights and file",
                            ))
                        }
                    };
                    Some(Component::Grid(HeightGrid {
                        origin,
                        spacing,
                        nx,
                        ny,
                        heights: values.into(),
                        inv_spacing: [1.0 / spacing[0], 1.0 / spacing[1]],
                    }))
                }
            };
            if let Some(comp) = comp {
                components.push(comp);
            }
            stored.push(c.clone());
        }
        Ok(Terrain {
            components,
            config: stored,
        })
    }

    /// A terrain from its JSON form: a list of component objects, or one object. Errors name the
    /// component (`terrain[2]: …`).
    pub fn from_json_value(value: serde_json::Value, base_dir: Option<&Path>) -> Result<Terrain> {
        let items = match value {
            serde_json::Value::Array(items) => items,
            serde_json::Value::Null => Vec::new(),
            other => vec![other],
        };
        let mut configs = Vec::with_capacity(items.len().min(MAX_COMPONENTS + 1));
        for (k, item) in items.into_iter().enumerate() {
            // NaN and infinities have no JSON form (Python's float("nan") arrives as null):
            // name the height rather than failing on a type.
            if let Some(rows) = item.get("heights").and_then(|h| h.as_array()) {
                for (r, row) in rows.iter().enumerate() {
                    if let Some(cols) = row.as_array() {
                        if let Some(c) = cols.iter().position(|v| v.is_null()) {
                            return Err(invalid(
                                format!("terrain[{k}].heights[{r}][{c}]"),
                                "NaN (null)",
                                "heights must be finite",
                            ));
                        }
                    }
                }
            }
            configs.push(crate::config::from_json::<TerrainConfig>(
                &item,
                "terrain",
                &format!("terrain[{k}]"),
            )?);
        }
        Terrain::new(&configs, base_dir)
    }

    /// A height map from row-major heights (`ny` rows of `nx`), validated like a `grid` component.
    pub fn grid(
        origin: [f64; 2],
        spacing: [f64; 2],
        nx: usize,
        ny: usize,
        heights: Vec<f64>,
    ) -> Result<Terrain> {
        if heights.len() != nx.saturating_mul(ny) {
            return Err(NaxleError::DimensionMismatch {
                what: "terrain grid heights".into(),
                expected: nx.saturating_mul(ny),
                found: heights.len(),
            });
        }
        let rows: Vec<Vec<f64>> = if nx == 0 {
            Vec::new()
        } else {
            heights.chunks(nx).map(|r| r.to_vec()).collect()
        };
        Terrain::new(
            &[TerrainConfig::Grid {
                origin,
                spacing,
                heights: Some(rows),
                file: None,
            }],
            None,
        )
    }

    /// The components as configured (grid files are kept as paths).
    pub fn config(&self) -> &[TerrainConfig] {
        &self.config
    }

    /// The components with every grid's heights inline (a grid read from a file gets its
    /// `heights`, no `file`): a description that rebuilds this terrain anywhere
    /// ([`Terrain::new`] with no base directory gives the same heights, bit for bit).
    pub fn resolved_config(&self) -> Vec<TerrainConfig> {
        let mut grids = self.components.iter().filter_map(|c| match c {
            Component::Grid(g) => Some(g),
            _ => None,
        });
        self.config
            .iter()
            .map(|c| match c {
                TerrainConfig::Grid {
                    origin, spacing, ..
                } => {
                    let heights = grids
                        .next()
                        .map(|g| g.heights.chunks(g.nx.max(1)).map(<[f64]>::to_vec).collect());
                    TerrainConfig::Grid {
                        origin: *origin,
                        spacing: *spacing,
                        heights,
                        file: None,
                    }
                }
                other => other.clone(),
            })
            .collect()
    }

    /// Whether the terrain is the plane `z = 0` (no component other than `flat`).
    #[inline]
    pub fn is_flat(&self) -> bool {
        self.components.is_empty()
    }

    /// The grid components (for drawing and export).
    pub fn grids(&self) -> impl Iterator<Item = &HeightGrid> {
        self.components.iter().filter_map(|c| match c {
            Component::Grid(g) => Some(g),
            _ => None,
        })
    }

    /// Height `f(x, y)` [m].
    #[inline]
    pub fn height(&self, x: f64, y: f64) -> f64 {
        self.height_gradient(x, y).0
    }

    /// Height `f(x, y)` and gradient `(∂f/∂x, ∂f/∂y)`. Allocates nothing.
    #[inline]
    pub fn height_gradient(&self, x: f64, y: f64) -> (f64, [f64; 2]) {
        let (h, g, _) = self.evaluate::<false>(x, y);
        (h, g)
    }

    /// Height, gradient and Hessian `(∂²f/∂x², ∂²f/∂x∂y, ∂²f/∂y²)` (for the analytic
    /// Jacobians; the Hessian of a grid jumps across its cells, a C¹ interpolant's). Allocates
    /// nothing.
    #[inline]
    pub fn height_gradient_hessian(&self, x: f64, y: f64) -> (f64, [f64; 2], [f64; 3]) {
        self.evaluate::<true>(x, y)
    }

    /// Height, gradient and, with `HESSIAN`, the Hessian (zeros otherwise).
    #[inline(always)]
    fn evaluate<const HESSIAN: bool>(&self, x: f64, y: f64) -> (f64, [f64; 2], [f64; 3]) {
        let mut h = 0.0;
        let mut g = [0.0; 2];
        let mut hess = [0.0; 3];
        // Adds `f''(s) d dᵀ` of a function of `s = d · (x, y)`.
        let along = |hess: &mut [f64; 3], f2: f64, dir: &[f64; 2]| {
            if HESSIAN {
                hess[0] += f2 * dir[0] * dir[0];
                hess[1] += f2 * dir[0] * dir[1];
                hess[2] += f2 * dir[1] * dir[1];
            }
        };
        for c in &self.components {
            match c {
                Component::Plane { sx, sy, h0 } => {
                    h += h0 + sx * x + sy * y;
                    g[0] += sx;
                    g[1] += sy;
                }
                Component::Waves {
                    amplitude,
                    k,
                    dir,
                    phase,
                } => {
                    let s = x * dir[0] + y * dir[1];
                    let (sn, cs) = sin_cos(k * s + phase);
                    h += amplitude * sn;
                    let d = amplitude * k * cs;
                    g[0] += d * dir[0];
                    g[1] += d * dir[1];
                    along(&mut hess, -amplitude * k * k * sn, dir);
                }
                Component::Ridge {
                    position,
                    half_width,
                    k,
                    height,
                    dir,
                } => {
                    let s = x * dir[0] + y * dir[1] - position;
                    if s.abs() < *half_width {
                        let (sn, cs) = sin_cos(k * s);
                        h += height * cs * cs;
                        // d/ds H cos²(ks) = −H k sin(2ks)
                        let d = -height * k * 2.0 * sn * cs;
                        g[0] += d * dir[0];
                        g[1] += d * dir[1];
                        // d²/ds² = −2 H k² cos(2ks)
                        along(&mut hess, -2.0 * height * k * k * (cs * cs - sn * sn), dir);
                    }
                }
                Component::Bump {
                    center,
                    radius,
                    height,
                } => {
                    let (dx, dy) = (x - center[0], y - center[1]);
                    let d2 = dx * dx + dy * dy;
                    if d2 < radius * radius {
                        let d = d2.sqrt();
                        let a = PI / radius;
                        let (sn, cs) = sin_cos(a * d);
                        h += 0.5 * height * (1.0 + cs);
                        if d > 0.0 {
                            let dd = -0.5 * height * a * sn / d;
                            g[0] += dd * dx;
                            g[1] += dd * dy;
                        }
                        if HESSIAN {
                            // f'' u uᵀ + (f'/d)(I − u uᵀ) radially; f'' I at the centre.
                            let f2 = -0.5 * height * a * a * cs;
                            if d > 0.0 {
                                let f1_d = -0.5 * height * a * sn / d;
                                let (ux, uy) = (dx / d, dy / d);
                                hess[0] += f2 * ux * ux + f1_d * (1.0 - ux * ux);
                                hess[1] += (f2 - f1_d) * ux * uy;
                                hess[2] += f2 * uy * uy + f1_d * (1.0 - uy * uy);
                            } else {
                                hess[0] += f2;
                                hess[2] += f2;
                            }
                        }
                    }
                }
                Component::Grid(grid) => {
                    let (gh, gg, gs) = grid.evaluate::<HESSIAN>(x, y);
                    h += gh;
                    g[0] += gg[0];
                    g[1] += gg[1];
                    if HESSIAN {
                        for (a, b) in hess.iter_mut().zip(gs) {
                            *a += b;
                        }
                    }
                }
            }
        }
        (h, g, hess)
    }
}

fn resolve(base_dir: Option<&Path>, path: &str) -> PathBuf {
    let p = Path::new(path);
    match base_dir {
        Some(dir) if p.is_relative() => dir.join(p),
        _ => p.to_path_buf(),
    }
}

fn check_size(field: &str, nx: usize, ny: usize) -> Result<()> {
    if nx < 2 || ny < 2 {
        return Err(invalid(
            field,
            format!("{ny} rows x {nx} columns"),
            "a grid needs at least 2 x 2 heights",
        ));
    }
    if nx.saturating_mul(ny) > MAX_GRID_POINTS {
        return Err(invalid(
            field,
            format!("{ny} rows x {nx} columns"),
            format!("a grid holds at most {MAX_GRID_POINTS} heights"),
        ));
    }
    Ok(())
}

fn check_finite(field: &str, nx: usize, values: &[f64]) -> Result<()> {
    if let Some((idx, v)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(invalid(
            format!("{field}[{}][{}]", idx / nx, idx % nx),
            v,
            "heights must be finite",
        ));
    }
    Ok(())
}

fn rows_to_grid(field: &str, rows: &[Vec<f64>]) -> Result<(usize, usize, Vec<f64>)> {
    let ny = rows.len();
    let nx = rows.first().map_or(0, Vec::len);
    for (k, row) in rows.iter().enumerate() {
        if row.len() != nx {
            return Err(invalid(
                format!("{field}[{k}]"),
                format!("{} values", row.len()),
                format!("every row needs the same number of heights as row 0 ({nx})"),
            ));
        }
    }
    check_size(field, nx, ny)?;
    let values: Vec<f64> = rows.iter().flatten().copied().collect();
    check_finite(field, nx, &values)?;
    Ok((nx, ny, values))
}

fn read_grid_file(field: &str, path: &Path) -> Result<(usize, usize, Vec<f64>)> {
    let bad = |why: String| invalid(field, path.display(), why);
    // A CSV value takes at most ~40 bytes; an .npy 8 (or 4) per value plus a header. A larger
    // file (or a device, a pipe) is refused after that many bytes.
    let bytes = crate::config::read_bounded(path, (MAX_GRID_POINTS as u64) * 40 + 65_536)
        .map_err(|e| {
            bad(format!(
                "cannot read the file: {e} (no grid of at most {MAX_GRID_POINTS} heights is that large)"
            ))
        })?;
    let is_npy = bytes.starts_with(b"\x93NUMPY");
    let (nx, ny, values) = if is_npy {
        parse_npy(&bytes).map_err(bad)?
    } else {
        let text = std::str::from_utf8(&bytes)
            .map_err(|_| bad("neither an .npy file nor UTF-8 CSV text".into()))?;
        parse_csv(text).map_err(bad)?
    };
    check_size(field, nx, ny)?;
    check_finite(field, nx, &values)?;
    Ok((nx, ny, values))
}

/// CSV: one line per row, values separated by commas and/or whitespace; blank lines and lines
/// starting with `#` are skipped.
fn parse_csv(text: &str) -> std::result::Result<(usize, usize, Vec<f64>), String> {
    let mut values = Vec::new();
    let mut nx = 0;
    let mut ny = 0;
    for (ln, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut count = 0;
        for tok in line
            .split(|c: char| c == ',' || c.is_whitespace())
            .filter(|t| !t.is_empty())
        {
            let v: f64 = tok.parse().map_err(|_| {
                let shown: String = tok.chars().take(40).collect();
                format!("line {}: `{shown}` is not a number", ln + 1)
            })?;
            values.push(v);
            count += 1;
            if values.len() > MAX_GRID_POINTS {
                return Err(format!("more than {MAX_GRID_POINTS} heights"));
            }
        }
        if ny == 0 {
            nx = count;
        } else if count != nx {
            return Err(format!(
                "line {}: {count} values, but the first row has {nx} (rows must not be ragged)",
                ln + 1
            ));
        }
        ny += 1;
    }
    Ok((nx, ny, values))
}

/// `.npy` versions 1–3, a 2-D C-order array of little-endian `f8` or `f4`.
fn parse_npy(bytes: &[u8]) -> std::result::Result<(usize, usize, Vec<f64>), String> {
    let err = |s: &str| format!("malformed .npy file: {s}");
    if bytes.len() < 10 {
        return Err(err("too short"));
    }
    let major = bytes[6];
    let (hlen, start): (usize, usize) = match major {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 => {
            if bytes.len() < 12 {
                return Err(err("too short"));
            }
            (
                u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
                12,
            )
        }
        _ => return Err(err(&format!("unsupported version {major}"))),
    };
    let end = start
        .checked_add(hlen)
        .filter(|&e| e <= bytes.len() && hlen <= 65_536)
        .ok_or_else(|| err("header length beyond the file"))?;
    let header = std::str::from_utf8(&bytes[start..end]).map_err(|_| err("header is not text"))?;
    let descr = dict_value(header, "descr").ok_or_else(|| err("no 'descr'"))?;
    let width = match descr.trim_matches(|c| c == '\'' || c == '"') {
        "<f8" => 8,
        "<f4" => 4,
        d => {
            let shown: String = d.chars().take(20).collect();
            return Err(format!(
                ".npy dtype {shown} not supported: save the heights as float64 or float32"
            ));
        }
    };
    let fortran = dict_value(header, "fortran_order").ok_or_else(|| err("no 'fortran_order'"))?;
    if fortran.trim() != "False" {
        return Err(".npy array is in Fortran order: save it in C order".into());
    }
    let shape = dict_value(header, "shape").ok_or_else(|| err("no 'shape'"))?;
    let dims: Vec<usize> = shape
        .trim_matches(|c| c == '(' || c == ')')
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<usize>().map_err(|_| err("bad shape")))
        .collect::<std::result::Result<_, _>>()?;
    let [ny, nx] = dims[..] else {
        return Err(format!(
            ".npy array has {} dimensions: a grid needs a 2-D array (rows along y)",
            dims.len()
        ));
    };
    let count = nx
        .checked_mul(ny)
        .filter(|&c| c <= MAX_GRID_POINTS)
        .ok_or_else(|| format!("more than {MAX_GRID_POINTS} heights"))?;
    let data = &bytes[end..];
    if data.len() != count * width {
        return Err(err(&format!(
            "{} data bytes for a {ny} x {nx} array of {width}-byte floats",
            data.len()
        )));
    }
    let values = if width == 8 {
        data.chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])))
            .collect()
    } else {
        data.chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap_or([0; 4])) as f64)
            .collect()
    };
    Ok((nx, ny, values))
}

/// The text of a value in a Python dict literal (the `.npy` header), up to the next top-level
/// comma.
fn dict_value<'a>(header: &'a str, key: &str) -> Option<&'a str> {
    let pos = header
        .find(&format!("'{key}'"))
        .or_else(|| header.find(&format!("\"{key}\"")))?;
    let rest = &header[pos + key.len() + 2..];
    let rest = rest.trim_start().strip_prefix(':')?.trim_start();
    let mut depth = 0i32;
    for (i, ch) in rest.char_indices() {
        match ch {
            '(' | '[' => depth += 1,
            ')' | ']' => depth -= 1,
            ',' | '}' if depth == 0 => return Some(rest[..i].trim()),
            _ => {}
        }
    }
    Some(rest.trim())
}

/// `(sin x, cos x)` with one range reduction and the fdlibm kernels (within 1–2 ulp of `std`
/// for `|x| < 8·10⁵`; `std`'s pair beyond): the terrain's waves, ridges and bumps need both and
/// `f64::sin_cos` computes them separately, which doubled the terrain's cost per wheel.
#[inline(always)]
#[allow(clippy::excessive_precision)] // fdlibm's constants, as published
pub(crate) fn sin_cos(x: f64) -> (f64, f64) {
    const FRAC_2_PI: f64 = std::f64::consts::FRAC_2_PI;
    // π/2 in three parts with trailing zero bits, so that n · P1 and n · P2 are exact for
    // |n| < 2^20 (fdlibm's `pio2_1`, `pio2_2`, `pio2_3`).
    const P1: f64 = 1.570_796_326_734_125_614_17e0;
    const P2: f64 = 6.077_100_506_303_965_976_6e-11;
    const P3: f64 = 2.022_266_248_711_166_455_8e-21;
    if x.is_nan() || x.abs() >= 8.0e5 {
        return x.sin_cos();
    }
    // Round to nearest by the 1.5·2^52 trick (`f64::round` is a libm call on baseline x86-64).
    const SHIFT: f64 = 6_755_399_441_055_744.0;
    let n = (x * FRAC_2_PI + SHIFT) - SHIFT;
    let r = ((x - n * P1) - n * P2) - n * P3;
    let z = r * r;
    // fdlibm __kernel_sin and __kernel_cos on [−π/4, π/4], their polynomials in z evaluated by
    // Estrin's scheme (a third of Horner's dependency chain).
    let z2 = z * z;
    let z4 = z2 * z2;
    let ps = (-1.666_666_666_666_663_243_48e-1 + z * 8.333_333_333_322_489_461_24e-3)
        + z2 * (-1.984_126_982_985_794_931_34e-4 + z * 2.755_731_370_707_006_767_89e-6)
        + z4 * (-2.505_076_025_340_686_341_95e-8 + z * 1.589_690_995_211_550_102_21e-10);
    let sin_r = r + z * r * ps;
    let pc = (4.166_666_666_666_660_190_37e-2 + z * -1.388_888_888_887_410_957_49e-3)
        + z2 * (2.480_158_728_947_672_941_78e-5 + z * -2.755_731_435_139_066_330_35e-7)
        + z4 * (2.087_572_321_298_174_827_90e-9 + z * -1.135_964_755_778_819_482_65e-11);
    let cr = z * pc;
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    let cos_r = w + (((1.0 - w) - hz) + z * cr);
    match (n as i64) & 3 {
        0 => (sin_r, cos_r),
        1 => (cos_r, -sin_r),
        2 => (-sin_r, -cos_r),
        _ => (-cos_r, sin_r),
    }
}

/// The second derivatives of the Catmull–Rom weights at `t ∈ [0, 1]`.
#[inline(always)]
fn catmull_rom_second(t: f64) -> [f64; 4] {
    [
        0.5 * (4.0 - 6.0 * t),
        0.5 * (-10.0 + 18.0 * t),
        0.5 * (8.0 - 18.0 * t),
        0.5 * (-2.0 + 6.0 * t),
    ]
}

/// Catmull–Rom weights and their derivatives at `t ∈ [0, 1]` for the points `p₋₁, p₀, p₁, p₂`.
#[inline(always)]
fn catmull_rom(t: f64) -> ([f64; 4], [f64; 4]) {
    let t2 = t * t;
    let t3 = t2 * t;
    (
        [
            0.5 * (-t + 2.0 * t2 - t3),
            0.5 * (2.0 - 5.0 * t2 + 3.0 * t3),
            0.5 * (t + 4.0 * t2 - 3.0 * t3),
            0.5 * (-t2 + t3),
        ],
        [
            0.5 * (-1.0 + 4.0 * t - 3.0 * t2),
            0.5 * (-10.0 * t + 9.0 * t2),
            0.5 * (1.0 + 8.0 * t - 9.0 * t2),
            0.5 * (-2.0 * t + 3.0 * t2),
        ],
    )
}

impl HeightGrid {
    /// Cell index and local coordinate along one axis; `clamped` when the point lies outside.
    #[inline(always)]
    fn locate(u: f64, n: usize) -> (usize, f64, bool) {
        let last = (n - 1) as f64;
        let (u, clamped) = if u < 0.0 {
            (0.0, true)
        } else if u > last {
            (last, true)
        } else if u.is_nan() {
            (0.0, true)
        } else {
            (u, false)
        };
        // u ≥ 0 here: truncation is the floor (`f64::floor` is a libm call on baseline x86-64).
        let i = (u as usize).min(n - 2);
        (i, u - i as f64, clamped)
    }

    /// The height at column `i` (may be −1 or `n_x`: linear ghosts), row `k` likewise.
    #[inline(always)]
    fn at(&self, i: isize, k: isize) -> f64 {
        let (nx, ny) = (self.nx as isize, self.ny as isize);
        let raw = |i: isize, k: isize| self.heights[(k * nx + i) as usize];
        let col = |k: isize| -> f64 {
            if i < 0 {
                2.0 * raw(0, k) - raw(1, k)
            } else if i >= nx {
                2.0 * raw(nx - 1, k) - raw(nx - 2, k)
            } else {
                raw(i, k)
            }
        };
        if k < 0 {
            2.0 * col(0) - col(1)
        } else if k >= ny {
            2.0 * col(ny - 1) - col(ny - 2)
        } else {
            col(k)
        }
    }

    /// Height and gradient (bicubic Catmull–Rom; clamped outside the grid).
    #[inline]
    pub fn height_gradient(&self, x: f64, y: f64) -> (f64, [f64; 2]) {
        let (h, g, _) = self.evaluate::<false>(x, y);
        (h, g)
    }

    /// Height, gradient and, with `HESSIAN`, the Hessian `(h_xx, h_xy, h_yy)` (zero along a
    /// clamped axis, like the gradient).
    #[inline(always)]
    fn evaluate<const HESSIAN: bool>(&self, x: f64, y: f64) -> (f64, [f64; 2], [f64; 3]) {
        let [ix, iy] = self.inv_spacing;
        let (i, tx, cx) = Self::locate((x - self.origin[0]) * ix, self.nx);
        let (k, ty, cy) = Self::locate((y - self.origin[1]) * iy, self.ny);
        let (wx, dwx) = catmull_rom(tx);
        let (wy, dwy) = catmull_rom(ty);
        let (ddwx, ddwy) = if HESSIAN {
            (catmull_rom_second(tx), catmull_rom_second(ty))
        } else {
            ([0.0; 4], [0.0; 4])
        };
        let (mut h, mut hx, mut hy) = (0.0, 0.0, 0.0);
        let (mut hxx, mut hxy, mut hyy) = (0.0, 0.0, 0.0);
        let interior = i >= 1 && i + 2 < self.nx && k >= 1 && k + 2 < self.ny;
        for b in 0..4 {
            let (mut row, mut drow, mut ddrow) = (0.0, 0.0, 0.0);
            if interior {
                // The 4 × 4 neighbourhood lies inside: no ghost values.
                let start = (k + b - 1) * self.nx + i - 1;
                let v = &self.heights[start..start + 4];
                for a in 0..4 {
                    row += wx[a] * v[a];
                    drow += dwx[a] * v[a];
                    if HESSIAN {
                        ddrow += ddwx[a] * v[a];
                    }
                }
            } else {
                let kk = k as isize + b as isize - 1;
                for a in 0..4 {
                    let v = self.at(i as isize + a as isize - 1, kk);
                    row += wx[a] * v;
                    drow += dwx[a] * v;
                    if HESSIAN {
                        ddrow += ddwx[a] * v;
                    }
                }
            }
            h += wy[b] * row;
            hx += wy[b] * drow;
            hy += dwy[b] * row;
            if HESSIAN {
                hxx += wy[b] * ddrow;
                hxy += dwy[b] * drow;
                hyy += ddwy[b] * row;
            }
        }
        let gx = if cx { 0.0 } else { hx * ix };
        let gy = if cy { 0.0 } else { hy * iy };
        let hess = if HESSIAN {
            [
                if cx { 0.0 } else { hxx * ix * ix },
                if cx || cy { 0.0 } else { hxy * ix * iy },
                if cy { 0.0 } else { hyy * iy * iy },
            ]
        } else {
            [0.0; 3]
        };
        (h, [gx, gy], hess)
    }
}

/// Reads terrain components from a file: TOML with `[[terrain]]` tables, or JSON (a list of
/// components, or an object with a `terrain` list). Relative grid files in it are relative to
/// the file's folder: the returned folder is the one to pass to [`Terrain::new`].
pub fn read_terrain_file(path: &Path) -> Result<(Vec<TerrainConfig>, PathBuf)> {
    // A terrain file may hold inline grids: up to 256 MiB (larger grids go in an .npy file).
    let configs = crate::config::read_list_file(
        path,
        "terrain",
        256 << 20,
        "terrain",
        " (put large grids in an .npy file)",
    )?;
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
    Ok((configs, dir))
}

/// Everything outside the robot: the ground's shape, its base surface and the surface patches on
/// it (MODEL.md §3.1, §8; `docs/terrain.md`). The one value that travels beside a
/// [`crate::Model`] into the dynamics, the energy, the equilibrium and the simulation.
#[derive(Clone, Debug, PartialEq)]
pub struct World {
    /// The base traction surface (where no patch lies).
    pub surface: crate::traction::Surface,
    /// The terrain (flat by default).
    pub terrain: Terrain,
    /// The surface patches (none by default): other surfaces in places, later ones on top.
    pub patches: crate::patches::SurfacePatches,
}

impl World {
    /// A world of `surface` over `terrain`, no patches.
    pub fn new(surface: crate::traction::Surface, terrain: Terrain) -> World {
        World {
            surface,
            terrain,
            patches: crate::patches::SurfacePatches::none(),
        }
    }

    /// `surface` on flat ground.
    pub fn flat(surface: crate::traction::Surface) -> World {
        World::new(surface, Terrain::flat())
    }

    /// This world with `patches` (validated over its base surface).
    pub fn with_patches(mut self, patches: crate::patches::SurfacePatches) -> World {
        self.patches = patches;
        self
    }

    /// Labels of the world's surfaces by index, as the `surface` wheel output counts them: 0 its
    /// base surface, then each patch's surfaces in order (a preset name, `table`, or `<preset>
    /// (modified)`).
    pub fn surface_labels(&self) -> Vec<String> {
        let mut labels = vec![crate::patches::label(self.surface.config())];
        labels.extend(self.patches.surface_labels().iter().skip(1).cloned());
        labels
    }

    /// Checks that `model` can live in this world: a rigid robot needs flat ground (MODEL.md §9).
    pub fn check_model(&self, model: &crate::Model) -> Result<()> {
        check_terrain(model, &self.terrain)
    }

    /// The world as JSON, `{"surface": …, "terrain": […], "patches": […]}`: the base surface's
    /// configuration, the terrain's components with grids inline
    /// ([`Terrain::resolved_config`]) and the patches' configurations. [`World::from_json_value`]
    /// rebuilds the same world from it (what a recording keeps of its world).
    pub fn to_json_value(&self) -> serde_json::Value {
        serde_json::json!({
            "surface": self.surface.config().to_json_value(),
            "terrain": serde_json::to_value(self.terrain.resolved_config())
                .unwrap_or(serde_json::Value::Null),
            "patches": serde_json::to_value(self.patches.config())
                .unwrap_or(serde_json::Value::Null),
        })
    }

    /// The world of a [`World::to_json_value`]; errors name the field (`world.surface`, …) and
    /// what is wrong.
    pub fn from_json_value(value: &serde_json::Value) -> Result<World> {
        fn part<T: serde::de::DeserializeOwned>(value: &serde_json::Value, key: &str) -> Result<T> {
            let v = value.get(key).cloned().unwrap_or(serde_json::Value::Null);
            serde_json::from_value(v)
                .map_err(|e| invalid(format!("world.{key}"), e, "a valid configuration"))
        }
        let surface = crate::traction::Surface::new(&part(value, "surface")?)?;
        let terrain: Vec<TerrainConfig> = part(value, "terrain")?;
        let patches: Vec<crate::patches::PatchConfig> = part(value, "patches")?;
        let patches = crate::patches::SurfacePatches::new(&patches, &surface, "world.patches")?;
        Ok(World::new(surface, Terrain::new(&terrain, None)?).with_patches(patches))
    }
}

/// A rigid robot needs flat terrain (MODEL.md §9).
pub(crate) fn check_terrain(model: &crate::Model, terrain: &Terrain) -> Result<()> {
    if model.rigid && !terrain.is_flat() {
        return Err(invalid(
            "terrain",
            format!("{} components", terrain.config().len()),
            "a rigid robot (suspension = \"rigid\") needs flat terrain: its z, roll, pitch are held",
        ));
    }
    Ok(())
}

impl From<crate::traction::Surface> for World {
    fn from(surface: crate::traction::Surface) -> World {
        World::flat(surface)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fd(t: &Terrain, x: f64, y: f64) -> [f64; 2] {
        let e = 1e-6;
        [
            (t.height(x + e, y) - t.height(x - e, y)) / (2.0 * e),
            (t.height(x, y + e) - t.height(x, y - e)) / (2.0 * e),
        ]
    }

    #[test]
    fn gradients_match_finite_differences() {
        let rows: Vec<Vec<f64>> = (0..6)
            .map(|k| {
                (0..7)
                    .map(|i| ((i * 7 + k * 3) % 5) as f64 * 0.01)
                    .collect()
            })
            .collect();
        let t = Terrain::new(
            &[
                TerrainConfig::Plane {
                    slope: [0.05, -0.02],
                    height: 0.01,
                },
                TerrainConfig::Waves {
                    amplitude: 0.01,
                    wavelength: 0.7,
                    direction_deg: 20.0,
                    phase: 0.3,
                },
                TerrainConfig::Ridge {
                    position: 0.4,
                    width: 0.2,
                    height: 0.02,
                    direction_deg: 5.0,
                },
                TerrainConfig::Bump {
                    center: [0.3, -0.1],
                    radius: 0.15,
                    height: 0.015,
                },
                TerrainConfig::Grid {
                    origin: [-0.5, -0.4],
                    spacing: [0.2, 0.15],
                    heights: Some(rows),
                    file: None,
                },
            ],
            None,
        )
        .unwrap();
        for k in 0..200 {
            let x = -0.6 + 0.0071 * k as f64;
            let y = -0.5 + 0.0053 * ((k * 37) % 200) as f64;
            let (_, g) = t.height_gradient(x, y);
            let n = fd(&t, x, y);
            assert!(
                (g[0] - n[0]).abs() < 1e-6 && (g[1] - n[1]).abs() < 1e-6,
                "{x} {y}: {g:?} {n:?}"
            );
            // The Hessian against central differences of the gradient (the grid's Hessian
            // jumps at its cell lines, so points within the step of one are skipped).
            let (h0, g0, hess) = t.height_gradient_hessian(x, y);
            assert_eq!((h0, g0), t.height_gradient(x, y));
            let e = 1e-6;
            let near_line = |u: f64, o: f64, d: f64| {
                let c = (u - o) / d;
                (c - c.round()).abs() * d < 2.0 * e
            };
            if near_line(x, -0.5, 0.2) || near_line(y, -0.4, 0.15) {
                continue;
            }
            let gx = |x, y| t.height_gradient(x, y).1;
            let dxx = (gx(x + e, y)[0] - gx(x - e, y)[0]) / (2.0 * e);
            let dxy = (gx(x, y + e)[0] - gx(x, y - e)[0]) / (2.0 * e);
            let dyx = (gx(x + e, y)[1] - gx(x - e, y)[1]) / (2.0 * e);
            let dyy = (gx(x, y + e)[1] - gx(x, y - e)[1]) / (2.0 * e);
            for (a, b) in [
                (hess[0], dxx),
                (hess[1], dxy),
                (hess[1], dyx),
                (hess[2], dyy),
            ] {
                assert!((a - b).abs() < 1e-5 * (1.0 + b.abs()), "{x} {y}: {hess:?}");
            }
        }
    }

    #[test]
    fn fast_sin_cos_matches_std() {
        let mut worst: f64 = 0.0;
        for k in 0..200_001 {
            let x = -7.0e5 + 7.0 * k as f64 + 0.123 * (k % 7) as f64;
            for x in [x, x * 1e-5, x * 1e-3] {
                let (s, c) = sin_cos(x);
                let (ws, wc) = x.sin_cos();
                worst = worst.max((s - ws).abs()).max((c - wc).abs());
            }
        }
        assert!(worst < 1e-15, "worst |error| {worst:e}");
        for x in [f64::NAN, f64::INFINITY, 1e300, -9e5] {
            let (s, c) = sin_cos(x);
            let (ws, wc) = x.sin_cos();
            assert!(
                s.to_bits() == ws.to_bits() && c.to_bits() == wc.to_bits(),
                "{x}"
            );
        }
    }

    #[test]
    fn grid_reproduces_a_plane_and_is_clamped_outside() {
        let f = |x: f64, y: f64| 0.1 + 0.03 * x - 0.07 * y;
        let (nx, ny) = (5, 4);
        let heights: Vec<f64> = (0..ny)
            .flat_map(|k| (0..nx).map(move |i| f(1.0 + 0.5 * i as f64, -1.0 + 0.25 * k as f64)))
            .collect();
        let t = Terrain::grid([1.0, -1.0], [0.5, 0.25], nx, ny, heights).unwrap();
        for k in 0..50 {
            let x = 1.0 + 2.0 * (k as f64 / 49.0);
            let y = -1.0 + 0.75 * ((k * 13 % 50) as f64 / 49.0);
            let (h, g) = t.height_gradient(x, y);
            assert!((h - f(x, y)).abs() < 1e-14, "{x} {y}");
            assert!((g[0] - 0.03).abs() < 1e-13 && (g[1] + 0.07).abs() < 1e-13);
        }
        let (h, g) = t.height_gradient(10.0, -1.5);
        assert!((h - f(3.0, -1.0)).abs() < 1e-14 && g == [0.0, 0.0]);
    }

    #[test]
    fn bad_components_name_their_field() {
        let e = Terrain::from_json_value(
            serde_json::json!([{"kind": "flat"}, {"kind": "plane", "slope": [0, 0]},
                               {"kind": "waves", "amplitude": 0.1, "wavelength": 0.0}]),
            None,
        )
        .unwrap_err();
        assert!(e.to_string().contains("terrain[2].wavelength"), "{e}");
        let e = Terrain::from_json_value(serde_json::json!([{"kind": "hill"}]), None).unwrap_err();
        assert!(
            e.to_string().contains("terrain[0]") && e.to_string().contains("hill"),
            "{e}"
        );
        let ragged =
            serde_json::json!({"kind": "grid", "spacing": [1, 1], "heights": [[0, 1], [0]]});
        let e = Terrain::from_json_value(ragged, None).unwrap_err();
        assert!(e.to_string().contains("terrain[0].heights[1]"), "{e}");
        let small = serde_json::json!({"kind": "grid", "spacing": [1, 1], "heights": [[0, 1]]});
        assert!(Terrain::from_json_value(small, None).is_err());
        let missing =
            serde_json::json!({"kind": "grid", "spacing": [1, 1], "file": "/nonexistent/g.csv"});
        let e = Terrain::from_json_value(missing, None).unwrap_err();
        assert!(e.to_string().contains("terrain[0].file"), "{e}");
    }

    #[test]
    fn grid_files_csv_and_npy() {
        let dir = std::env::temp_dir().join(format!("naxle-terrain-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("g.csv"), "# heights\n0, 0.1, 0.2\n0.3 0.4 0.5\n").unwrap();
        let mut npy = b"\x93NUMPY\x01\x00".to_vec();
        let mut header = "{'descr': '<f8', 'fortran_order': False, 'shape': (2, 3), }".to_string();
        while (10 + header.len() + 1) % 64 != 0 {
            header.push(' ');
        }
        header.push('\n');
        npy.extend_from_slice(&(header.len() as u16).to_le_bytes());
        npy.extend_from_slice(header.as_bytes());
        for v in [0.0, 0.1, 0.2, 0.3, 0.4, 0.5f64] {
            npy.extend_from_slice(&v.to_le_bytes());
        }
        std::fs::write(dir.join("g.npy"), &npy).unwrap();
        let load = |name: &str| {
            Terrain::new(
                &[TerrainConfig::Grid {
                    origin: [0.0, 0.0],
                    spacing: [1.0, 1.0],
                    heights: None,
                    file: Some(name.into()),
                }],
                Some(&dir),
            )
        };
        let a = load("g.csv").unwrap();
        let b = load("g.npy").unwrap();
        assert_eq!(
            a.grids().next().unwrap().heights,
            b.grids().next().unwrap().heights
        );
        assert_eq!(a.grids().next().unwrap().heights.len(), 6);
        assert!((a.height(1.0, 1.0) - 0.4).abs() < 1e-15);
        std::fs::write(dir.join("bad.csv"), "0 1 2\n0 1\n").unwrap();
        assert!(load("bad.csv").unwrap_err().to_string().contains("ragged"));
        std::fs::write(dir.join("bad.npy"), &npy[..npy.len() - 3]).unwrap();
        assert!(load("bad.npy")
            .unwrap_err()
            .to_string()
            .contains("malformed"));
        std::fs::remove_dir_all(&dir).ok();
    }
}
