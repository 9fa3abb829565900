//! streak-render
