//! streak-usd
