//! ns/event of the compiled monitor and the dense WFA (8, 32, 128 states), and file load time.
//!
//! `cargo bench -p tp2p-monitor --bench monitor`

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use tp2p_monitor::{AcceptingWfa, DenseWfa, Event, Params, TaskFile};

const EVENTS: usize = 1000;
const K: u16 = 8;

/// The prototype's mix: 45% ε, 50% off-task, 5% the next event of sigma_max.
fn stream(wfa: &AcceptingWfa<128>) -> Vec<Event> {
    let mut m = wfa.monitor();
    let mut x: u32 = 12345;
    (0..EVENTS)
        .map(|_| {
            x = x.wrapping_mul(1_103_515_245).wrapping_add(12345);
            let r = (x >> 16) % 100;
            let e = if r < 45 {
                Event::EPSILON
            } else if r < 95 {
                // Any event other than the expected one.
                let next = m.expected().map_or(0, Event::id);
                Event::new((next + 1 + u16::try_from(r).unwrap() % (K - 1)) % K)
            } else {
                m.expected().unwrap_or(Event::new(0))
            };
            m.step(e).unwrap();
            e
        })
        .collect()
}

fn sigma(n: usize) -> AcceptingWfa<128> {
    let s: Vec<Event> = (0..n)
        .map(|i| Event::new(u16::try_from(i).unwrap() % K))
        .collect();
    AcceptingWfa::new(&s, K, Params::paper()).unwrap()
}

fn dense_bench<const N: usize>(c: &mut Criterion, wfa: &AcceptingWfa<128>, events: &[Event]) {
    let mut g = c.benchmark_group("dense_f32");
    g.throughput(Throughput::Elements(EVENTS as u64));
    let dense = Box::new(DenseWfa::<f32, N, { K as usize }>::from_accepting(wfa).unwrap());
    g.bench_function(BenchmarkId::from_parameter(N), |b| {
        b.iter(|| {
            let mut t = dense.start();
            for &e in events {
                dense.step(&mut t, black_box(e)).unwrap();
            }
            dense.weight(&t)
        });
    });
    g.finish();
}

fn benches(c: &mut Criterion) {
    for n_states in [8usize, 32, 128] {
        let wfa = sigma(n_states - 1);
        let events = stream(&wfa);
        let mut g = c.benchmark_group("monitor");
        g.throughput(Throughput::Elements(EVENTS as u64));
        g.bench_function(BenchmarkId::from_parameter(n_states), |b| {
            b.iter(|| {
                let mut m = wfa.monitor();
                for &e in &events {
                    m.step(black_box(e)).unwrap();
                }
                m.log_score()
            });
        });
        g.finish();
        match n_states {
            8 => dense_bench::<8>(c, &wfa, &events),
            32 => dense_bench::<32>(c, &wfa, &events),
            _ => dense_bench::<128>(c, &wfa, &events),
        }
    }

    let mut g = c.benchmark_group("load");
    for n in [2usize, 8, 32] {
        let names: Vec<String> = (0..K).map(|i| format!("event_name_{i}")).collect();
        let refs: Vec<&str> = names.iter().map(String::as_str).collect();
        let s: Vec<Event> = (0..n)
            .map(|i| Event::new(u16::try_from(i).unwrap() % K))
            .collect();
        let wfa = AcceptingWfa::<64>::new(&s, K, Params::paper()).unwrap();
        let task: TaskFile = TaskFile::new(&refs, wfa).unwrap();
        let mut buf = vec![0u8; task.encoded_len_bound()];
        let bytes = task.store(&mut buf).unwrap().to_vec();
        g.throughput(Throughput::Bytes(bytes.len() as u64));
        g.bench_function(BenchmarkId::new("sigma_len", n), |b| {
            b.iter(|| {
                TaskFile::<64, 64>::load(black_box(&bytes))
                    .unwrap()
                    .wfa()
                    .len()
            });
        });
    }
    g.finish();
}

criterion_group!(monitor, benches);
criterion_main!(monitor);
