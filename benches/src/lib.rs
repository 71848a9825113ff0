//! Benchmarks of naxle (see benches/benches).
