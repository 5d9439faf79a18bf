//! The numerical core behind [`crate::solve`]: flat layout, parallel evaluation, Schur
//! complement and the faer factorisations. Nothing here is public API except through
//! [`Engine`], which the benchmarks drive one phase at a time.

pub(crate) mod layout;
pub(crate) mod shared;
pub(crate) mod small;
