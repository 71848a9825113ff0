//! The per-wheel output record: every per-wheel quantity a run reports, defined once.
//!
//! [`WheelOutputs`] holds `W` values (one state) or `T × W` values (a trajectory) of each
//! quantity; [`WheelOutputs::QUANTITIES`] lists them with name, unit and meaning, in the order of
//! [`WheelOutputs::columns`]. Every front end derives its view from this list: the Python dicts
//! (`Robot.wheel_state`, `Trajectory.wheels`), the MCAP `/naxle/wheels` message and its reader,
//! the CSV columns of `naxle export`. Adding a quantity means adding one line to the macro below
//! and filling it in [`crate::dynamics`]. [`Power`], the power terms of an evaluation, lives here
//! too: it is an output of the dynamics that the energy functions report.

/// The power terms of MODEL.md §10; `total = dE/dt`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Power {
    /// Motor input `Σ τ_j θm'_j` [W].
    pub input: f64,
    /// Traction power `Σ F_x (ρ' − r θw') + F_y η'` [W] (≤ 0 for dissipative models).
    pub traction: f64,
    /// Rolling-resistance power `Σ M_j θw'_j` [W].
    pub rolling: f64,
    /// Damping loss `2D` [W].
    pub damping: f64,
    /// `dE/dt = input + traction + rolling − damping`.
    pub total: f64,
}

/// One per-wheel output quantity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Quantity {
    /// Field name, as spelled in Python dicts, MCAP messages and CSV columns.
    pub name: &'static str,
    /// SI unit (`""` for a dimensionless quantity).
    pub unit: &'static str,
    /// What it is, with the symbol of MODEL.md.
    pub doc: &'static str,
}

macro_rules! wheel_outputs {
    ($( $field:ident [$unit:literal] $doc:literal ),* $(,)?) => {
        /// Per-wheel outputs: `W` values of each quantity for one state, or `T × W` (row-major)
        /// for a trajectory. See [`WheelOutputs::QUANTITIES`] for names, units and meanings.
        #[derive(Clone, Debug, Default, PartialEq)]
        pub struct WheelOutputs {
            $(
                #[doc = $doc]
                #[doc = concat!("Unit: `", $unit, "`.")]
                pub $field: Vec<f64>,
            )*
        }

        impl WheelOutputs {
            /// The quantities, in [`WheelOutputs::columns`] order.
            pub const QUANTITIES: &'static [Quantity] = &[
                $( Quantity { name: stringify!($field), unit: $unit, doc: $doc }, )*
            ];

            /// Every quantity's values, in [`WheelOutputs::QUANTITIES`] order.
            pub fn columns(&self) -> [&Vec<f64>; WHEEL_QUANTITY_COUNT] {
                [ $( &self.$field, )* ]
            }

            /// Every quantity's values, mutable, in [`WheelOutputs::QUANTITIES`] order.
            pub fn columns_mut(&mut self) -> [&mut Vec<f64>; WHEEL_QUANTITY_COUNT] {
                [ $( &mut self.$field, )* ]
            }
        }

        /// Number of per-wheel quantities.
        pub const WHEEL_QUANTITY_COUNT: usize = [$( stringify!($field), )*].len();
    };
}

wheel_outputs! {
    normal_load ["N"] "Normal load `N_j` (MODEL.md §8.1).",
    slip_ratio [""] "Slip ratio `κ_j`.",
    slip_angle ["rad"] "Slip angle `α_j`.",
    slip_velocity ["m/s"] "Slip velocity `s_j = r θw'_j − ρ'_j`.",
    longitudinal_slip ["m"] "Accumulated longitudinal slip `r θw_j − ρ_j`.",
    lateral_slip ["m"] "Accumulated lateral slip `η_j`.",
    force_x ["N"] "Longitudinal traction force `F_x,j`.",
    force_y ["N"] "Lateral traction force `F_y,j`.",
    rolling_moment ["N·m"] "Rolling-resistance moment `M_j`.",
    rho_dot ["m/s"] "Travel rate `ρ'_j` of the traction point.",
    eta_dot ["m/s"] "Lateral rate `η'_j` of the traction point.",
    upper_compression ["m"] "Upper spring compression `δ_u,j`.",
    lower_compression ["m"] "Lower spring compression `δ_l,j`.",
    terrain_height ["m"] "Terrain height `f_j` under the contact point (MODEL.md v2 §3.1).",
    surface [""] "Index of the surface of largest blend weight under the contact point: 0 the base surface, then the patches' surfaces in order (`World::surface_labels`; `docs/terrain.md`).",
}

impl WheelOutputs {
    /// `w` zeros of every quantity.
    pub fn zeros(w: usize) -> WheelOutputs {
        let mut out = WheelOutputs::default();
        for c in out.columns_mut() {
            c.resize(w, 0.0);
        }
        out
    }

    /// Empty columns with room for `n` values each (no reallocation while recording).
    pub fn with_capacity(n: usize) -> WheelOutputs {
        let mut out = WheelOutputs::default();
        for c in out.columns_mut() {
            c.reserve_exact(n);
        }
        out
    }

    /// Appends every quantity of `other` (one state's `W` values, or more) to `self`.
    pub fn extend_from(&mut self, other: &WheelOutputs) {
        for (dst, src) in self.columns_mut().into_iter().zip(other.columns()) {
            dst.extend_from_slice(src);
        }
    }

    /// The values of the quantity called `name`, if there is one.
    pub fn column(&self, name: &str) -> Option<&Vec<f64>> {
        let k = Self::QUANTITIES.iter().position(|q| q.name == name)?;
        Some(self.columns()[k])
    }

    /// The values of the quantity called `name`, mutable, if there is one.
    pub fn column_mut(&mut self, name: &str) -> Option<&mut Vec<f64>> {
        let k = Self::QUANTITIES.iter().position(|q| q.name == name)?;
        self.columns_mut().into_iter().nth(k)
    }

    /// Rows `k0..k1` of a trajectory's `T × w` columns.
    pub fn rows(&self, w: usize, k0: usize, k1: usize) -> WheelOutputs {
        let mut out = WheelOutputs::default();
        for (dst, src) in out.columns_mut().into_iter().zip(self.columns()) {
            dst.extend_from_slice(&src[k0 * w..k1 * w]);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_list_names_every_field_once_in_column_order() {
        let mut o = WheelOutputs::zeros(2);
        assert_eq!(WheelOutputs::QUANTITIES.len(), WHEEL_QUANTITY_COUNT);
        for (k, c) in o.columns_mut().into_iter().enumerate() {
            c[1] = k as f64;
        }
        for (k, q) in WheelOutputs::QUANTITIES.iter().enumerate() {
            assert_eq!(o.column(q.name).unwrap()[1], k as f64, "{}", q.name);
        }
        assert_eq!(o.slip_ratio[1], 1.0);
        assert_eq!(o.surface[1], (WHEEL_QUANTITY_COUNT - 1) as f64);
        let mut names: Vec<_> = WheelOutputs::QUANTITIES.iter().map(|q| q.name).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), WHEEL_QUANTITY_COUNT);
        assert!(o.column("nope").is_none());
    }

    #[test]
    fn extend_and_rows_round_trip() {
        let mut a = WheelOutputs::zeros(2);
        a.force_x = vec![1.0, 2.0];
        let mut t = WheelOutputs::with_capacity(6);
        t.extend_from(&a);
        a.force_x = vec![3.0, 4.0];
        t.extend_from(&a);
        assert_eq!(t.force_x, vec![1.0, 2.0, 3.0, 4.0]);
        assert_eq!(t.rows(2, 1, 2).force_x, vec![3.0, 4.0]);
        assert_eq!(t.rows(2, 1, 2).normal_load, vec![0.0, 0.0]);
    }
}
