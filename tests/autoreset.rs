//! `Batch::step_autoreset` against what it replaced: `Batch::step`, then `Batch::reset` of the ended envs
//! (SAME_STEP) or of the envs that ended at the previous step (NEXT_STEP), on two batches from the same
//! seeds under the same random gaits, with many episode ends (falls, a 3-stride limit, perturbations).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use _rhex::batch::{Autoreset, Batch};
use _rhex::params::{Config, Gait, GAIT_BOUNDS};
use _rhex::task::TaskSpec;

const N: usize = 6;

fn batches() -> (Batch, Batch) {
    let mut task = TaskSpec { max_strides: 3, ..TaskSpec::default() };
    task.perturbation.probability = 0.3;
    let seeds: Vec<u64> = (0..N as u64).map(|i| 40 + i).collect();
    let ours = Batch::new(N, Config::default(), task.clone(), &seeds, 2).unwrap();
    let reference = Batch::new(N, Config::default(), task, &seeds, 1).unwrap();
    (ours, reference)
}

/// Random gaits over a quarter of each range around its middle (many falls, some completed episodes).
fn gaits(rng: &mut ChaCha8Rng) -> Vec<Gait> {
    let jog = Config::default().gait().to_array();
    (0..N)
        .map(|_| {
            let mut g = jog;
            for (f, v) in g.iter_mut().enumerate() {
                let (lo, hi, _, _) = GAIT_BOUNDS[f];
                let span = 0.05 * (hi.min(10.0 * *v) - lo);
                *v = (*v + rng.random_range(-span..=span)).clamp(lo + 1e-9, hi - 1e-9);
            }
            Gait::from_array(g)
        })
        .collect()
}

#[test]
fn same_step_autoreset_equals_a_step_then_a_reset_of_the_ended_envs() {
    let (mut ours, mut reference) = batches();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut ends = 0;
    for t in 0..40 {
        let g = gaits(&mut rng);
        let rows = ours.step_autoreset(&g, Autoreset::SameStep, None).unwrap();
        let stepped = reference.step(&g, None);
        let ended: Vec<bool> = stepped.iter().map(|r| r.terminated || r.truncated).collect();
        let reset = reference.reset(None, Some(&ended)).unwrap();
        for i in 0..N {
            let (row, s) = (&rows[i], &stepped[i]);
            assert_eq!((row.reward, row.terminated, row.truncated), (s.reward(), s.terminated, s.truncated), "{t} {i}");
            if ended[i] {
                ends += 1;
                assert_eq!(row.last, Some(*s), "step {t}, env {i}: the final result");
                assert_eq!(row.row, reset[i], "step {t}, env {i}: the reset's observation and info");
            } else {
                assert_eq!((row.last, row.row), (None, *s), "step {t}, env {i}");
            }
        }
    }
    assert!(ends >= 40, "{ends} episode ends");
}

#[test]
fn next_step_autoreset_equals_a_step_then_a_reset_of_the_envs_that_ended_before() {
    let (mut ours, mut reference) = batches();
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let mut pending = [false; N];
    let mut resets = 0;
    for t in 0..40 {
        let g = gaits(&mut rng);
        let rows = ours.step_autoreset(&g, Autoreset::NextStep, Some(&pending)).unwrap();
        let stepped = reference.step(&g, None);
        let reset = reference.reset(None, Some(&pending)).unwrap();
        for i in 0..N {
            let row = &rows[i];
            assert_eq!(row.last, None);
            if pending[i] {
                resets += 1;
                assert_eq!(
                    (row.row, row.reward, row.terminated, row.truncated),
                    (reset[i], 0.0, false, false),
                    "{t} {i}"
                );
            } else {
                let s = &stepped[i];
                assert_eq!((row.row, row.reward), (*s, s.reward()), "step {t}, env {i}");
            }
            pending[i] = row.terminated || row.truncated;
        }
    }
    assert!(resets >= 20, "{resets} resets");
}
