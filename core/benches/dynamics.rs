//! Criterion benchmarks of the dynamics algorithms on both robots at a fixed
//! random state: `cargo bench -p stride-core --bench dynamics`. For the
//! side-by-side table with pinocchio run `scripts/bench_dynamics.sh`.

mod common;

use common::{Bench, CASES, robots_dir};
use criterion::{Criterion, criterion_group, criterion_main};

fn dynamics(c: &mut Criterion) {
    for robot in ["point_foot", "wheel_legged_humanoid"] {
        let mut bench = Bench::new(&robots_dir().join(robot));
        let mut group = c.benchmark_group(robot);
        for &(name, run) in CASES {
            bench.prepare();
            group.bench_function(name, |b| b.iter(|| run(&mut bench)));
        }
        group.finish();
    }
}

criterion_group!(benches, dynamics);
criterion_main!(benches);
