//! SplitMix64: a tiny, seedable generator so that bootstrap intervals and permutation
//! p-values are the same bytes on every machine and thread count (the shared one of
//! [`soe_scenario::hash`]).

pub use soe_scenario::hash::SplitMix64;
