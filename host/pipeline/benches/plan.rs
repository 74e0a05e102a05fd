//! The planner on the product and one whole `tp2p demo` pipeline run.
//!
//! `cargo bench -p tp2p-pipeline --bench plan`

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use tp2p_monitor::{AcceptingWfa, Event, Params};
use tp2p_pipeline::{self as pipeline, PipelineConfig};
use tp2p_plan::warehouse::WarehouseSystem;
use tp2p_plan::{EventMap, Objective, PlanConfig, PlanOutcome, TransitionSystem, plan};
use tp2p_warehouse::{TRUE_TASK, Warehouse};

fn task(names: &[&str], word: &[&str]) -> (AcceptingWfa<16>, EventMap) {
    let id = |w: &str| {
        names
            .iter()
            .position(|n| *n == w)
            .map(|i| Event::new(u16::try_from(i).unwrap()))
    };
    let seq: Vec<Event> = word.iter().map(|w| id(w).unwrap()).collect();
    let wfa =
        AcceptingWfa::new(&seq, u16::try_from(names.len()).unwrap(), Params::paper()).unwrap();
    (wfa, EventMap::new(names, id))
}

fn bench(c: &mut Criterion) {
    let env = Warehouse::fixed();
    let system = WarehouseSystem::new(&env);
    let names = system.events();
    let truth: Vec<&str> = TRUE_TASK.iter().map(|e| e.name()).collect();
    let (wfa, map) = task(&names, &truth);
    c.bench_function("plan exact, true task, fixed warehouse", |b| {
        b.iter(|| {
            let o = plan(&system, &wfa, &map, &PlanConfig::default()).unwrap();
            assert!(matches!(o, PlanOutcome::Found(_)));
            black_box(o)
        });
    });
    // An ordering the warehouse cannot follow: the exact search proves it by exhaustion.
    let (wfa2, map2) = task(&names, &["open_door", "pickup_key"]);
    c.bench_function("plan exact, unreachable ordering (exhaustive)", |b| {
        b.iter(|| black_box(plan(&system, &wfa2, &map2, &PlanConfig::default()).unwrap()));
    });
    let soft = PlanConfig {
        objective: Objective::Soft,
        ..PlanConfig::default()
    };
    c.bench_function("plan soft, true task, fixed warehouse", |b| {
        b.iter(|| black_box(plan(&system, &wfa, &map, &soft).unwrap()));
    });
    let mut group = c.benchmark_group("pipeline");
    group.sample_size(20);
    group.bench_function(
        "one tp2p demo run (24 rollouts, 15 judgments, seed 0)",
        |b| {
            b.iter(|| black_box(pipeline::run(&PipelineConfig::default(), |_| {}).unwrap()));
        },
    );
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
