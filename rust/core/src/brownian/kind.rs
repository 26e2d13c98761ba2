//! How a path's Brownian increments are drawn: one stream, or a tree that
//! refines the same path.

use serde::{Deserialize, Serialize};

/// `stream`: one normal per step in step order (fastest; changing dt draws
/// a new path). `tree`: a bisection tree per segment between output times, so
/// halving dt refines the same path (steps per segment become powers of 2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BrownianKind {
    #[default]
    Stream,
    Tree,
}

impl BrownianKind {
    pub fn is_stream(&self) -> bool {
        *self == BrownianKind::Stream
    }
}
