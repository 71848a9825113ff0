//! `Terrain`: the ground's shape `z = f(x, y)` (MODEL.md v2 §3.1), a thin wrapper of the core's
//! validated [`naxle_core::Terrain`], and the conversion of `terrain=` arguments.

use std::sync::Arc;

use naxle_core::patches::MAX_PATCHES;
use naxle_core::terrain::MAX_GRID_POINTS;
use naxle_core::{Surface as CoreSurface, SurfacePatches, Terrain as CoreTerrain, World};
use numpy::ndarray::{ArrayD, Zip};
use numpy::{
    AllowTypeChange, IntoPyArray, PyArrayDyn, PyArrayLike2, PyArrayLikeDyn, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple, PyType};

use crate::convert::{from_json, to_json, to_json_finite_at};
use crate::errors::{config_error, guarded};
use crate::robot::surface_arg;

/// The ground's shape ``z = f(x, y)`` (MODEL.md v2 §3.1): the sum of terrain components
/// (none: flat ground).
///
/// ``Terrain(spec)`` takes a component dict (``{"kind": "ridge", "position": 1.0, "width": 0.3,
/// "height": 0.03}``), a list of them, or ``None`` (flat). Kinds: ``flat``, ``plane``
/// (``slope``, ``height``), ``waves`` (``amplitude``, ``wavelength``, ``direction_deg``,
/// ``phase``), ``ridge`` (``position``, ``width``, ``height``, ``direction_deg``), ``bump``
/// (``center``, ``radius``, ``height``) and ``grid`` (``origin``, ``spacing``, ``heights`` rows
/// along y, or ``file``: a CSV or .npy path). Height maps from NumPy:
/// ``Terrain.grid(heights, origin=(x0, y0), spacing=(dx, dy))``. Invalid input raises
/// ``ConfigError`` naming the field (``terrain[2].wavelength``). Terrains compare equal, and
/// pickle, by their components.
///
/// Builds and validates a terrain.
#[pyclass(module = "naxle._naxle", frozen, eq)]
pub struct Terrain {
    pub(crate) terrain: Arc<CoreTerrain>,
}

impl PartialEq for Terrain {
    fn eq(&self, other: &Self) -> bool {
        self.terrain == other.terrain
    }
}

/// A terrain from `None` (flat), a `Terrain`, a component dict or a list of them.
pub(crate) fn terrain_arg(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Arc<CoreTerrain>> {
    match obj {
        None => Ok(Arc::new(CoreTerrain::flat())),
        Some(o) if o.is_none() => Ok(Arc::new(CoreTerrain::flat())),
        Some(o) => {
            if let Ok(t) = o.cast::<Terrain>() {
                return Ok(t.get().terrain.clone());
            }
            if !(o.is_instance_of::<pyo3::types::PyDict>()
                || o.is_instance_of::<PyList>()
                || o.is_instance_of::<pyo3::types::PyTuple>())
            {
                return Err(config_error(format!(
                    "`terrain` must be a naxle.Terrain, a component dict, a list of them or None; got {}",
                    o.get_type().name()?
                )));
            }
            let value = to_json(o, "the terrain")?;
            Ok(Arc::new(guarded(|| {
                CoreTerrain::from_json_value(value, None)
            })?))
        }
    }
}

/// The world of `surface` over `terrain` (cheap: grids are shared, not copied).
pub(crate) fn world(surface: &CoreSurface, terrain: &CoreTerrain) -> World {
    World::new(surface.clone(), terrain.clone())
}

/// Surface patches over `base` from `None` (none), a patch dict or a list (tuple) of them
/// (`docs/terrain.md`, "Surface patches"); NumPy arrays inside are read as lists. Errors are
/// `ConfigError`s naming `patches[k].<field>`.
pub(crate) fn patches_arg(
    obj: Option<&Bound<'_, PyAny>>,
    base: &CoreSurface,
) -> PyResult<SurfacePatches> {
    let Some(o) = obj.filter(|o| !o.is_none()) else {
        return Ok(SurfacePatches::none());
    };
    let value = if o.is_instance_of::<PyDict>() {
        // One patch: `patches[0]`.
        serde_json::Value::Array(vec![to_json_finite_at(o, "the patches", "patches[0]")?])
    } else if o.is_instance_of::<PyList>() || o.is_instance_of::<PyTuple>() {
        // The count is checked before anything is converted.
        if o.len()? > MAX_PATCHES {
            return Err(config_error(format!(
                "invalid parameter `patches` = {} patches: at most {MAX_PATCHES} patches",
                o.len()?
            )));
        }
        to_json_finite_at(o, "the patches", "patches")?
    } else {
        return Err(config_error(format!(
            "`patches` must be a patch dict, a list of them or None; got {}",
            o.get_type().name()?
        )));
    };
    guarded(|| SurfacePatches::from_json_value(&value, base, "patches"))
}

/// The world of the Python arguments `surface`, `terrain` and `patches` (each converted and
/// validated by the core).
pub(crate) fn world_arg(
    surface: &Bound<'_, PyAny>,
    terrain: Option<&Bound<'_, PyAny>>,
    patches: Option<&Bound<'_, PyAny>>,
) -> PyResult<World> {
    let surface = surface_arg(surface)?;
    let terrain = terrain_arg(terrain)?;
    let patches = patches_arg(patches, &surface)?;
    Ok(world(&surface, &terrain).with_patches(patches))
}

/// The patches of a world as a list of dicts (the schema of `patches=`).
pub(crate) fn patches_list<'py>(
    py: Python<'py>,
    patches: &SurfacePatches,
) -> PyResult<Bound<'py, PyAny>> {
    let value = serde_json::to_value(patches.config()).map_err(|e| config_error(e.to_string()))?;
    from_json(py, &value)
}

fn pair(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<[f64; 2]> {
    let v: Vec<f64> = obj
        .extract()
        .map_err(|_| config_error(format!("`{what}` must be a pair of numbers (x, y)")))?;
    match v[..] {
        [a, b] => Ok([a, b]),
        _ => Err(config_error(format!(
            "`{what}` must be a pair of numbers (x, y); got {} values",
            v.len()
        ))),
    }
}

/// Broadcasts `x`, `y` (array-likes or numbers) and evaluates `f` at every point; a float for two
/// scalars, else an array of the broadcast shape.
fn map_points<'py, const N: usize>(
    py: Python<'py>,
    x: &Bound<'py, PyAny>,
    y: &Bound<'py, PyAny>,
    f: impl Fn(f64, f64) -> [f64; N] + Sync,
) -> PyResult<Vec<Bound<'py, PyAny>>> {
    let xs = x
        .extract::<PyArrayLikeDyn<'py, f64, AllowTypeChange>>()
        .map_err(|e| config_error(format!("`x` must be a number or an array of numbers: {e}")))?;
    let ys = y
        .extract::<PyArrayLikeDyn<'py, f64, AllowTypeChange>>()
        .map_err(|e| config_error(format!("`y` must be a number or an array of numbers: {e}")))?;
    let scalar = xs.ndim() == 0 && ys.ndim() == 0;
    let (xa, ya) = (xs.as_array(), ys.as_array());
    let shape: Vec<usize> = {
        let (a, b) = (xa.shape(), ya.shape());
        let n = a.len().max(b.len());
        let mut out = vec![0; n];
        for k in 0..n {
            let da = if k + a.len() >= n {
                a[k + a.len() - n]
            } else {
                1
            };
            let db = if k + b.len() >= n {
                b[k + b.len() - n]
            } else {
                1
            };
            out[k] = match (da, db) {
                (p, q) if p == q => p,
                (1, q) => q,
                (p, 1) => p,
                _ => {
                    return Err(config_error(format!(
                        "`x` (shape {a:?}) and `y` (shape {b:?}) cannot be broadcast together"
                    )))
                }
            };
        }
        out
    };
    let xb = xa
        .broadcast(shape.clone())
        .ok_or_else(|| config_error("`x` and `y` cannot be broadcast together"))?;
    let yb = ya
        .broadcast(shape.clone())
        .ok_or_else(|| config_error("`x` and `y` cannot be broadcast together"))?;
    let mut outs: Vec<ArrayD<f64>> = (0..N).map(|_| ArrayD::zeros(shape.clone())).collect();
    py.detach(|| {
        for k in 0..N {
            Zip::from(&mut outs[k])
                .and(&xb)
                .and(&yb)
                .for_each(|o, &a, &b| *o = f(a, b)[k]);
        }
    });
    outs.into_iter()
        .map(|a| {
            if scalar {
                a.iter()
                    .next()
                    .copied()
                    .unwrap_or(f64::NAN)
                    .into_pyobject(py)
                    .map(|f| f.into_any())
                    .map_err(PyErr::from)
            } else {
                let arr: Bound<'py, PyArrayDyn<f64>> = a.into_pyarray(py);
                Ok(arr.into_any())
            }
        })
        .collect::<PyResult<Vec<_>>>()
}

#[pymethods]
impl Terrain {
    #[new]
    #[pyo3(signature = (spec = None))]
    fn new(spec: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        Ok(Terrain {
            terrain: terrain_arg(spec)?,
        })
    }

    /// A height map from a 2-D array (``n_y`` rows along y of ``n_x`` heights, at least
    /// 2 × 2): row ``k`` at ``y0 + k dy``, column ``i`` at ``x0 + i dx`` (defaults: origin
    /// ``(0, 0)``, spacing ``(1, 1)``). Bicubic Catmull–Rom between samples; clamped outside.
    #[classmethod]
    #[pyo3(signature = (heights, origin = None, spacing = None))]
    fn grid(
        _cls: &Bound<'_, PyType>,
        heights: &Bound<'_, PyAny>,
        origin: Option<&Bound<'_, PyAny>>,
        spacing: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Terrain> {
        let origin = origin.map_or(Ok([0.0, 0.0]), |o| pair(o, "origin"))?;
        let spacing = spacing.map_or(Ok([1.0, 1.0]), |s| pair(s, "spacing"))?;
        let arr = heights
            .extract::<PyArrayLike2<'_, f64, AllowTypeChange>>()
            .map_err(|e| config_error(format!("`heights` must be a 2-D array of numbers: {e}")))?;
        let a = arr.as_array();
        let (ny, nx) = (a.nrows(), a.ncols());
        if nx.saturating_mul(ny) > MAX_GRID_POINTS {
            return Err(config_error(format!(
                "invalid parameter `terrain[0].heights` = {ny} rows x {nx} columns: a grid holds at most {MAX_GRID_POINTS} heights"
            )));
        }
        let flat: Vec<f64> = a.iter().copied().collect();
        Ok(Terrain {
            terrain: Arc::new(guarded(|| {
                CoreTerrain::grid(origin, spacing, nx, ny, flat)
            })?),
        })
    }

    /// The component kinds with a one-line description each.
    #[staticmethod]
    fn kinds() -> Vec<(String, String)> {
        naxle_core::terrain::TERRAIN_KINDS
            .iter()
            .map(|(k, d)| (k.to_string(), d.to_string()))
            .collect()
    }

    /// Height ``f(x, y)`` [m]; vectorised: arrays broadcast like NumPy, two numbers give a
    /// float.
    fn height<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        y: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let t = &self.terrain;
        let mut out = map_points::<1>(py, x, y, |a, b| [t.height(a, b)])?;
        Ok(out.remove(0))
    }

    /// The gradient ``(∂f/∂x, ∂f/∂y)``; vectorised like ``height``.
    fn gradient<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        y: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let t = &self.terrain;
        let mut out = map_points::<2>(py, x, y, |a, b| t.height_gradient(a, b).1)?;
        let gy = out.remove(1);
        Ok((out.remove(0), gy))
    }

    /// Whether the terrain is flat ground ``z = 0``.
    #[getter]
    fn is_flat(&self) -> bool {
        self.terrain.is_flat()
    }

    /// The components as a list of dicts (the scenario-file schema).
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let value =
            serde_json::to_value(self.terrain.config()).map_err(|e| config_error(e.to_string()))?;
        from_json(py, &value)
    }

    fn __len__(&self) -> usize {
        self.terrain.config().len()
    }

    /// Pickles by components.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyType>, (Bound<'py, PyAny>,))> {
        let c = slf.get().config(slf.py())?;
        Ok((slf.get_type(), (c,)))
    }

    pub(crate) fn __repr__(&self) -> String {
        let kinds: Vec<String> = self
            .terrain
            .config()
            .iter()
            .map(|c| {
                serde_json::to_value(c)
                    .ok()
                    .and_then(|v| v.get("kind").and_then(|k| k.as_str().map(String::from)))
                    .unwrap_or_default()
            })
            .collect();
        if kinds.is_empty() {
            "Terrain(flat)".into()
        } else {
            format!("Terrain({})", kinds.join(" + "))
        }
    }
}
