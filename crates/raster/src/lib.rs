//! streak-raster
