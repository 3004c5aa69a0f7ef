//! The short pass CI runs (`cargo test -p spikelane-fuzz`): every target for a few hundred
//! cases (`SPIKELANE_FUZZ_CASES` to change it), and checks that the harness does catch what it
//! is there to catch: a panic, a hang, excess memory and a message without the file.

use spikelane_fuzz::{Case, Options, Outcome, Seed, Target, alloc, run, targets};
use std::time::Duration;

#[global_allocator]
static ALLOC: alloc::Counting = alloc::Counting;

/// The memory counters are the process's: one harness run at a time.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

fn cases() -> u64 {
    std::env::var("SPIKELANE_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(300)
}

#[test]
fn seeds_are_accepted_as_they_are() {
    let _serial = serial();
    for t in targets::all() {
        let dir = tempfile::tempdir().unwrap();
        for seed in (t.seeds)() {
            let files: Vec<_> = seed
                .files
                .iter()
                .map(|(name, bytes)| {
                    let p = dir.path().join(name);
                    std::fs::write(&p, bytes).unwrap();
                    p
                })
                .collect();
            for index in 0..2 {
                let case = Case {
                    index,
                    dir: dir.path().to_path_buf(),
                    files: files.clone(),
                };
                let out = (t.run)(&case);
                assert!(
                    out.error.is_none() && out.problems.is_empty(),
                    "{} seed {}: {:?}",
                    t.name,
                    seed.name,
                    out
                );
            }
        }
    }
}

#[test]
fn short_pass_of_every_target() {
    let _serial = serial();
    let opts = Options {
        cases: cases(),
        seed: 20_260_101,
        timeout: Duration::from_secs(30),
        ..Options::default()
    };
    for t in targets::all() {
        let fig = run(&t, &opts);
        eprintln!("{}", fig.summary());
        assert_eq!(
            fig.failed(),
            0,
            "{}:\n{}",
            fig.summary(),
            fig.failures.join("\n")
        );
        assert_eq!(fig.cases, opts.cases);
        assert!(fig.memory_measured);
        assert!(fig.refused > 0 && fig.accepted > 0, "{}", fig.summary());
    }
}

fn seed() -> Vec<Seed> {
    vec![Seed::one("s", "input.csv", b"a,b\n1,2\n".to_vec())]
}

fn target(run: fn(&Case) -> Outcome) -> Target {
    Target {
        name: "planted",
        about: "a planted failure",
        seeds: seed,
        run,
        file_named: true,
    }
}

fn few() -> Options {
    Options {
        cases: 5,
        timeout: Duration::from_millis(300),
        ..Options::default()
    }
}

#[test]
fn the_harness_catches_a_panic() {
    let _serial = serial();
    let fig = run(&target(|_| panic!("planted panic")), &few());
    assert_eq!(fig.panics, 5);
    assert!(
        fig.failures[0].contains("planted panic"),
        "{:?}",
        fig.failures
    );
}

#[test]
fn the_harness_catches_a_hang_and_stops() {
    let _serial = serial();
    let fig = run(
        &target(|_| {
            std::thread::sleep(Duration::from_secs(2));
            Outcome::accepted()
        }),
        &few(),
    );
    assert_eq!((fig.hangs, fig.cases), (1, 1));
}

#[test]
fn the_harness_catches_excess_memory() {
    let _serial = serial();
    let fig = run(
        &target(|_| {
            // Zeroed: counted at once, without the time of writing 200 MiB.
            let v = vec![0u8; 200 << 20];
            std::hint::black_box(&v);
            Outcome::accepted()
        }),
        // Memory, not time, is under test: a loaded machine must not make it a hang.
        &Options {
            timeout: Duration::from_secs(20),
            ..few()
        },
    );
    assert_eq!(fig.over_memory, 5, "{}", fig.summary());
}

#[test]
fn the_harness_catches_bad_messages() {
    let _serial = serial();
    let fig = run(
        &target(|case| {
            let long = "x".repeat(5000);
            let message = match case.index % 3 {
                0 => "something is wrong".to_string(),
                1 => format!("{}: {long}", case.files[0].display()),
                _ => format!(
                    "{}: No such file or directory (os error 2): No such file or directory (os error 2)",
                    case.files[0].display()
                ),
            };
            Outcome::refused(message, "k".into())
        }),
        &Options { cases: 3, ..few() },
    );
    assert_eq!(fig.bad, 3, "{:?}", fig.failures);
    let all = fig.failures.join("\n");
    assert!(all.contains("names none of the case's files"), "{all}");
    assert!(all.contains("more than 4096"), "{all}");
    assert!(all.contains("a clause said twice"), "{all}");
}
