//! Setpoint-table benchmarks (issue 4: one query with all fields ≤ 200 ns
//! median; loading the default table ≤ 50 ms). Run with
//! `cargo bench --bench table`; needs `lookup/default.table`.

use criterion::{Criterion, black_box, criterion_group, criterion_main};
use hvac_setpoint::cli::bench::query_inputs;
use hvac_setpoint::table::Table;

const TABLE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/lookup/default.table");

fn benches(c: &mut Criterion) {
    let table = Table::load(TABLE).expect("lookup/default.table");
    let mut i = 0u64;
    c.bench_function("table_query_all_fields", |b| {
        b.iter(|| {
            i = i.wrapping_add(1);
            let q = query_inputs(i);
            black_box(table.query(black_box(&q), 1))
        })
    });
    c.bench_function("table_load_default", |b| {
        b.iter(|| Table::load(black_box(TABLE)).unwrap())
    });
}

criterion_group! {
    name = table_benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(3));
    targets = benches
}
criterion_main!(table_benches);
