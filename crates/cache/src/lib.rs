//! streak-cache
