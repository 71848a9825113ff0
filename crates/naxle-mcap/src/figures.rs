//! Summary figures of a run: defined once in the core ([`naxle_core::Figures`]), stored in the
//! `naxle` metadata record under `figures`.

pub use naxle_core::Figures;
