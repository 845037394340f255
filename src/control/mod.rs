//! Controller blocks.
