//! The chain runner: determinism across thread counts, burn-in and thinning,
//! cancellation and exact resumption, error propagation, progress, and the
//! CSV draws writer.

use dpmm_core::chain::{
    ChainConfig, ChainError, CsvDrawWriter, CsvLayout, Progress, Runner, VecSink,
};
use dpmm_core::model::{Draw, Model, PlanStep};
use dpmm_core::{DpmmError, Result};
use rand::{Rng, RngExt};
use rand_distr::{Distribution, StandardNormal};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// AR(1) chain x' = rho x + sqrt(1 - rho^2) z, plus a sweep counter and a
/// 3-trajectory "assignment" that depends on x, so every output field moves.
struct Ar1 {
    rho: f64,
    /// Fail at this sweep of this chain (chain identified by the initial value).
    fail_at: Option<(u64, usize)>,
    nan_at: Option<usize>,
}

#[derive(Clone, Debug, PartialEq)]
struct Ar1State {
    x: f64,
    sweeps: usize,
    id: u64,
}

impl Model for Ar1 {
    type State = Ar1State;
    fn init<R: Rng + ?Sized>(&self, rng: &mut R) -> Result<Ar1State> {
        Ok(Ar1State {
            x: StandardNormal.sample(rng),
            sweeps: 0,
            id: rng.random(),
        })
    }
    fn sweep<R: Rng + ?Sized>(&self, s: &mut Ar1State, rng: &mut R) -> Result<()> {
        s.sweeps += 1;
        if let Some((id, at)) = self.fail_at
            && id == s.id
            && at == s.sweeps
        {
            return Err(DpmmError::Numerical {
                context: "deliberate failure".into(),
            });
        }
        let z: f64 = StandardNormal.sample(rng);
        s.x = self.rho * s.x + (1.0 - self.rho * self.rho).sqrt() * z;
        Ok(())
    }
    fn log_joint(&self, s: &Ar1State) -> f64 {
        -0.5 * s.x * s.x
    }
    fn scalar_names(&self) -> Vec<String> {
        vec!["x".into(), "sweeps".into()]
    }
    fn record(&self, s: &Ar1State) -> Draw {
        let nan = self.nan_at == Some(s.sweeps);
        Draw {
            scalars: vec![if nan { f64::NAN } else { s.x }, s.sweeps as f64],
            assignments: Some(vec![0, usize::from(s.x > 0.0), usize::from(s.x > 1.0) * 2]),
            coefficients: vec![],
        }
    }
    fn plan(&self) -> &[PlanStep] {
        &[]
    }
}

fn ar1() -> Ar1 {
    Ar1 {
        rho: 0.5,
        fail_at: None,
        nan_at: None,
    }
}

fn run_in_pool(threads: usize, config: ChainConfig) -> Vec<Vec<Draw>> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let sink = VecSink::new();
        let out = Runner::new(&ar1(), config).run(&sink).unwrap();
        assert!(out.is_complete());
        sink.into_chains()
    })
}

#[test]
fn identical_draws_with_one_and_two_threads() {
    let config = ChainConfig::new()
        .samples(200)
        .burn_in(20)
        .thin(3)
        .chains(5)
        .seed(99);
    let one = run_in_pool(1, config);
    let two = run_in_pool(2, config);
    assert_eq!(one, two);
    assert_eq!(one.len(), 5);
    // Independent streams: chains differ, and another seed gives other draws.
    assert_ne!(one[0][0].scalars[0], one[1][0].scalars[0]);
    let other = run_in_pool(2, config.seed(100));
    assert_ne!(one[0][0].scalars[0], other[0][0].scalars[0]);
}

#[test]
fn burn_in_and_thinning_keep_the_right_sweeps() {
    let config = ChainConfig::new()
        .samples(7)
        .burn_in(5)
        .thin(4)
        .chains(2)
        .seed(3);
    let draws = run_in_pool(2, config);
    for chain in &draws {
        let sweeps: Vec<f64> = chain.iter().map(|d| d.scalars[1]).collect();
        let expected: Vec<f64> = (1..=7).map(|i| (5 + 4 * i) as f64).collect();
        assert_eq!(sweeps, expected);
    }
}

#[test]
fn cancel_then_resume_reproduces_the_uninterrupted_run() {
    let config = ChainConfig::new()
        .samples(60)
        .burn_in(10)
        .thin(2)
        .chains(3)
        .seed(7);
    let full = run_in_pool(2, config);

    let flag = Arc::new(AtomicBool::new(false));
    let sink = VecSink::new();
    let stop = flag.clone();
    let model = ar1();
    let first = Runner::new(&model, config)
        .cancel_flag(flag.clone())
        .progress(move |p: Progress| {
            if p.chain == 1 && p.sweep == 41 {
                stop.store(true, Ordering::SeqCst);
            }
        })
        .run(&sink)
        .unwrap();
    assert!(first.was_cancelled() && !first.is_complete());
    let mut part = sink.into_chains();
    part.resize_with(3, Vec::new);

    flag.store(false, Ordering::SeqCst);
    let sink = VecSink::new();
    let second = Runner::new(&model, config)
        .resume(first.resume_points())
        .run(&sink)
        .unwrap();
    assert!(second.is_complete());
    let rest = sink.into_chains();
    for c in 0..3 {
        let mut joined = part[c].clone();
        joined.extend(rest[c].iter().cloned());
        assert_eq!(joined, full[c], "chain {c}");
        assert_eq!(
            first.chains[c].kept_this_run + second.chains[c].kept_this_run,
            60
        );
    }
}

#[test]
fn sweep_errors_name_chain_and_sweep() {
    // Find chain 1's identity from its init stream, then make it fail.
    let mut rng = dpmm_core::chain::stream(11, 1, 0);
    let id = ar1().init(&mut rng).unwrap().id;
    let model = Ar1 {
        fail_at: Some((id, 17)),
        ..ar1()
    };
    let config = ChainConfig::new().samples(50).burn_in(0).chains(3).seed(11);
    let err = Runner::new(&model, config)
        .run(&VecSink::new())
        .unwrap_err();
    assert!(
        matches!(
            err,
            ChainError::Sweep {
                chain: 1,
                sweep: 17,
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("chain 1, sweep 17"));

    let model = Ar1 {
        nan_at: Some(9),
        ..ar1()
    };
    let err = Runner::new(&model, config.chains(1))
        .run(&VecSink::new())
        .unwrap_err();
    assert!(matches!(err, ChainError::Sweep { sweep: 9, .. }), "{err}");
    assert!(err.to_string().contains("x = NaN"), "{err}");

    let err = Runner::new(&ar1(), config.thin(0))
        .run(&VecSink::new())
        .unwrap_err();
    assert!(matches!(err, ChainError::Config(_)));
}

#[test]
fn progress_is_called_once_per_sweep_per_chain() {
    let count = AtomicUsize::new(0);
    let config = ChainConfig::new()
        .samples(30)
        .burn_in(5)
        .thin(2)
        .chains(4)
        .seed(1);
    Runner::new(&ar1(), config)
        .progress(|p| {
            assert_eq!(p.total, 65);
            count.fetch_add(1, Ordering::Relaxed);
        })
        .run(&VecSink::new())
        .unwrap();
    assert_eq!(count.load(Ordering::Relaxed), 4 * 65);
}

fn parse_csv(text: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    (header, rows)
}

#[test]
fn csv_writer_layouts_round_trip_the_draws() {
    let config = ChainConfig::new().samples(25).burn_in(3).chains(2).seed(5);
    let names = vec!["t0".to_string(), "t1".into(), "t2".into()];
    for layout in [CsvLayout::ArviZ, CsvLayout::Posterior] {
        let writer = CsvDrawWriter::new(Vec::new(), names.clone(), layout);
        let mem = VecSink::new();
        Runner::new(&ar1(), config).run(&(&writer, &mem)).unwrap();
        let text = String::from_utf8(writer.into_inner().unwrap()).unwrap();
        let (header, rows) = parse_csv(&text);
        let draws = mem.into_chains();
        let lead = match layout {
            CsvLayout::ArviZ => vec!["chain", "draw"],
            CsvLayout::Posterior => vec![".chain", ".iteration", ".draw"],
        };
        let mut expected: Vec<String> = lead.iter().map(|s| s.to_string()).collect();
        expected.extend(["x", "sweeps", "K", "c[t0]", "c[t1]", "c[t2]"].map(String::from));
        assert_eq!(header, expected);
        assert_eq!(rows.len(), 50);
        let off = lead.len();
        for row in &rows {
            assert_eq!(row.len(), header.len());
            let (chain, index) = match layout {
                CsvLayout::ArviZ => (
                    row[0].parse::<usize>().unwrap(),
                    row[1].parse::<usize>().unwrap(),
                ),
                CsvLayout::Posterior => {
                    let c = row[0].parse::<usize>().unwrap() - 1;
                    let i = row[1].parse::<usize>().unwrap() - 1;
                    assert_eq!(row[2].parse::<usize>().unwrap(), c * 25 + i + 1);
                    (c, i)
                }
            };
            let d = &draws[chain][index];
            // Bit-exact round trip of the floats.
            assert_eq!(row[off].parse::<f64>().unwrap(), d.scalars[0]);
            let labels = d.assignments.as_ref().unwrap();
            let k = labels
                .iter()
                .collect::<std::collections::HashSet<_>>()
                .len();
            assert_eq!(row[off + 2].parse::<usize>().unwrap(), k);
            for (j, l) in labels.iter().enumerate() {
                assert_eq!(row[off + 3 + j].parse::<usize>().unwrap(), *l);
            }
        }
    }
}

#[test]
fn cancelled_run_leaves_a_valid_csv_that_resume_appends_to() {
    let dir = std::env::temp_dir().join(format!("dpmm-chain-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("draws.csv");
    let names = vec!["a".to_string(), "b".into(), "c".into()];
    let config = ChainConfig::new().samples(40).burn_in(0).chains(2).seed(8);
    let flag = Arc::new(AtomicBool::new(false));
    let stop = flag.clone();
    let writer = CsvDrawWriter::create(&path, names.clone(), CsvLayout::ArviZ, false).unwrap();
    let first = Runner::new(&ar1(), config)
        .cancel_flag(flag)
        .progress(move |p| {
            if p.sweep == 15 {
                stop.store(true, Ordering::SeqCst);
            }
        })
        .run(&writer)
        .unwrap();
    drop(writer);
    let (header, rows) = parse_csv(&std::fs::read_to_string(&path).unwrap());
    assert!(rows.len() < 80);
    assert!(rows.iter().all(|r| r.len() == header.len()));

    let writer = CsvDrawWriter::create(&path, names, CsvLayout::ArviZ, true).unwrap();
    Runner::new(&ar1(), config)
        .resume(first.resume_points())
        .run(&writer)
        .unwrap();
    drop(writer);
    let (header2, rows) = parse_csv(&std::fs::read_to_string(&path).unwrap());
    assert_eq!(header, header2);
    assert_eq!(rows.len(), 80, "no draw lost or repeated");
    let mut keys: Vec<(String, String)> =
        rows.iter().map(|r| (r[0].clone(), r[1].clone())).collect();
    keys.sort();
    keys.dedup();
    assert_eq!(keys.len(), 80);
    std::fs::remove_dir_all(&dir).unwrap();
}
