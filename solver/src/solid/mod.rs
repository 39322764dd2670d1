//! The fully Eulerian elastic particle (thesis ch. 2–3; SPEC §1, §3).
//!
//! [`elastic`] (the Oldroyd-rate B equation and the neo-Hookean stress as a cell kernel),
//! [`level_set`] (φ: initialisation, transport, reinitialisation, with its sub-module
//! `level_set::redistance`: the fast redistancings, the area correction and when to
//! reinitialise), [`interface`] (the zero
//! level: segments, polylines, area and moments of the solid, shape measures) and
//! [`fluid_solid`] (the coupled u, p, B, φ problem stepped in time), [`transport`] (φ
//! alone, carried by a given velocity) and [`solids`] (several solids in one φ: the shape
//! of each).

pub mod elastic;
pub mod fluid_solid;
pub mod interface;
pub mod level_set;
pub mod solids;
pub mod transport;
