//! Benchmarks for streak (see benches/).
