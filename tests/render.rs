//! Render tests (placeholder).
