//! The threads that share a step's two hot passes (the pair pass and the body pass).
//!
//! Why not rayon here: a step is ~0.1–0.5 ms, with two parallel passes and serial work
//! between them. A rayon worker that finds no work yields ~32 times (tens of µs) and then
//! sleeps on a futex, so most steps wake it again. On a virtual machine each wake of a halted
//! vCPU waits for the host to schedule it: on this project's 2-core machines, with the host
//! busy, a 2-thread pour spent 26–28 % of the machine's time stolen and ran *slower* than on
//! one thread (docs/dem.md, "session 16"). The team's helpers spin between passes instead
//! (briefly, then with yields, then they park: an idle simulation costs nothing), so the next
//! pass finds them awake.
//!
//! A pass is `n` work items, claimed one at a time by every thread (the caller included);
//! what an item computes does not depend on which thread runs it, so the results are the same
//! bits for any team size.

use std::panic::{AssertUnwindSafe, catch_unwind, resume_unwind};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;

/// Spins of a helper with nothing to do before it starts yielding, then before it parks. A
/// spin is a few ns; a yield ~0.5 µs when nothing else wants the core. So a helper stays
/// awake ~0.5–2 ms after a pass: longer than the serial work between two passes (a list
/// rebuild included), far shorter than a user would notice on an idle simulation.
const SPINS: u32 = 2_000;
const YIELDS: u32 = 2_000;

/// The job of the current pass: a type-erased `&dyn Fn(usize) + Sync` that lives on the
/// caller's stack until every item of the pass is done ([`Team::run`] waits for that).
#[derive(Clone, Copy)]
struct JobPtr(*const (dyn Fn(usize) + Sync));
// SAFETY: the pointee is `Sync`, and [`Team::run`] keeps it alive while helpers may call it.
unsafe impl Send for JobPtr {}

struct Shared {
    /// The pass number (bumped per pass; the helpers wait for a change).
    generation: AtomicU64,
    /// `generation << 32 | next item`: a claim is a compare-exchange that checks both, so a
    /// helper late from one pass can never take an item of the next.
    claim: AtomicU64,
    /// Items finished in the current pass.
    done: AtomicUsize,
    /// The current pass: its generation, item count and job.
    job: Mutex<Option<(u64, usize, JobPtr)>>,
    /// Parked helpers, and where they park.
    parked: AtomicUsize,
    park_lock: Mutex<()>,
    wake: Condvar,
    stop: AtomicBool,
    /// Set when an item panicked on a helper ([`Team::run`] panics in turn).
    panicked: AtomicBool,
}

/// A caller and `threads − 1` helper threads. `Team::new(1)` runs every pass on the caller.
pub(crate) struct Team {
    shared: Arc<Shared>,
    helpers: Vec<JoinHandle<()>>,
    generation: u64,
}

impl Team {
    pub(crate) fn new(threads: usize) -> Team {
        let shared = Arc::new(Shared {
            generation: AtomicU64::new(0),
            claim: AtomicU64::new(0),
            done: AtomicUsize::new(0),
            job: Mutex::new(None),
            parked: AtomicUsize::new(0),
            park_lock: Mutex::new(()),
            wake: Condvar::new(),
            stop: AtomicBool::new(false),
            panicked: AtomicBool::new(false),
        });
        let helpers = (1..threads.max(1))
            .map(|_| {
                let s = Arc::clone(&shared);
                std::thread::Builder::new()
                    .name("aggfab-dem".into())
                    .spawn(move || helper(&s))
                    .expect("could not start a DEM thread")
            })
            .collect();
        Team {
            shared,
            helpers,
            generation: 0,
        }
    }

    /// Threads that work a pass, the caller included.
    pub(crate) fn threads(&self) -> usize {
        self.helpers.len() + 1
    }

    /// Runs `f(i)` for every `i < n` across the team and returns when all are done.
    pub(crate) fn run(&mut self, n: usize, f: &(dyn Fn(usize) + Sync)) {
        if self.helpers.is_empty() || n <= 1 {
            (0..n).for_each(f);
            return;
        }
        assert!(n < u32::MAX as usize, "too many work items for one pass");
        let s = &*self.shared;
        self.generation += 1;
        let g = self.generation;
        s.done.store(0, Ordering::SeqCst);
        s.claim.store(g << 32, Ordering::SeqCst);
        // SAFETY (of the erasure): this function does not return before `done == n`, and a
        // helper calls the job only for an item it claimed in generation `g`, which counts
        // in `done` after the call; so the job outlives every call. Its lifetime is erased
        // only to pass it through `Shared`.
        let erased: *const (dyn Fn(usize) + Sync + '_) = f;
        let job = JobPtr(unsafe {
            std::mem::transmute::<
                *const (dyn Fn(usize) + Sync + '_),
                *const (dyn Fn(usize) + Sync + 'static),
            >(erased)
        });
        *s.job.lock().unwrap_or_else(|e| e.into_inner()) = Some((g, n, job));
        s.generation.store(g, Ordering::SeqCst);
        if s.parked.load(Ordering::SeqCst) > 0 {
            let _held = s.park_lock.lock().unwrap_or_else(|e| e.into_inner());
            s.wake.notify_all();
        }
        // The caller works too. A panicking item still counts as done (or the wait below
        // would never end); the first panic is resumed once no helper can be in the job.
        let mine: Mutex<Option<Box<dyn std::any::Any + Send>>> = Mutex::new(None);
        let each = |i: usize| {
            if let Err(p) = catch_unwind(AssertUnwindSafe(|| f(i))) {
                mine.lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .get_or_insert(p);
            }
        };
        work(s, g, n, each);
        let mut spins = 0u32;
        while s.done.load(Ordering::Acquire) < n {
            spins = spins.saturating_add(1);
            if spins < SPINS {
                std::hint::spin_loop();
            } else {
                std::thread::yield_now();
            }
        }
        let helper_panicked = s.panicked.swap(false, Ordering::SeqCst);
        if let Some(p) = mine.into_inner().unwrap_or_else(|e| e.into_inner()) {
            resume_unwind(p);
        }
        if helper_panicked {
            panic!("a DEM work item panicked on a helper thread");
        }
    }
}

impl Team {
    /// Runs `f(i, &mut items[i])` for every item across the team.
    pub(crate) fn for_each_mut<T: Send>(
        &mut self,
        items: &mut [T],
        f: impl Fn(usize, &mut T) + Sync,
    ) {
        struct Base<T>(*mut T);
        // SAFETY: the items are `Send`, and each is handed to one thread only (below).
        unsafe impl<T: Send> Sync for Base<T> {}
        let base = Base(items.as_mut_ptr());
        let base = &base;
        self.run(items.len(), &|i| {
            // SAFETY: `run` calls each `i < items.len()` exactly once (one claim per item), so
            // no two of these references alias, and `items` is borrowed until it returns.
            let item = unsafe { &mut *base.0.add(i) };
            f(i, item)
        });
    }
}

/// Claims and runs items of generation `g` until none is left.
fn work(s: &Shared, g: u64, n: usize, f: impl Fn(usize)) {
    loop {
        let v = s.claim.load(Ordering::Acquire);
        let i = (v & 0xffff_ffff) as usize;
        if v >> 32 != g || i >= n {
            return;
        }
        if s.claim
            .compare_exchange_weak(v, v + 1, Ordering::AcqRel, Ordering::Relaxed)
            .is_ok()
        {
            f(i);
            s.done.fetch_add(1, Ordering::Release);
        }
    }
}

fn helper(s: &Shared) {
    let mut seen = 0u64;
    loop {
        // Wait for the next pass: spin, then yield, then park.
        let mut idle = 0u32;
        loop {
            if s.stop.load(Ordering::SeqCst) {
                return;
            }
            if s.generation.load(Ordering::SeqCst) != seen {
                break;
            }
            idle = idle.saturating_add(1);
            if idle < SPINS {
                std::hint::spin_loop();
            } else if idle < SPINS + YIELDS {
                std::thread::yield_now();
            } else {
                let mut held = s.park_lock.lock().unwrap_or_else(|e| e.into_inner());
                s.parked.fetch_add(1, Ordering::SeqCst);
                while s.generation.load(Ordering::SeqCst) == seen && !s.stop.load(Ordering::SeqCst)
                {
                    held = s.wake.wait(held).unwrap_or_else(|e| e.into_inner());
                }
                s.parked.fetch_sub(1, Ordering::SeqCst);
                idle = 0;
            }
        }
        let Some((g, n, job)) = *s.job.lock().unwrap_or_else(|e| e.into_inner()) else {
            continue;
        };
        seen = g;
        // The job may be gone already (a pass that ended before this helper looked): it is
        // only dereferenced inside `work`'s calls, which happen for items claimed in `g`.
        let each = |i: usize| {
            // SAFETY: see `Team::run`: the job outlives every item claimed in its pass.
            let call = || unsafe { (*job.0)(i) };
            if catch_unwind(AssertUnwindSafe(call)).is_err() {
                s.panicked.store(true, Ordering::SeqCst);
            }
        };
        work(s, g, n, each);
    }
}

impl Drop for Team {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        {
            let _held = self
                .shared
                .park_lock
                .lock()
                .unwrap_or_else(|e| e.into_inner());
            self.shared.wake.notify_all();
        }
        for h in self.helpers.drain(..) {
            let _ = h.join();
        }
    }
}

impl Clone for Team {
    /// A new team of the same size (threads are not shared between simulations).
    fn clone(&self) -> Team {
        Team::new(self.threads())
    }
}

impl std::fmt::Debug for Team {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Team({} threads)", self.threads())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_item_runs_once_on_any_team_size_and_passes_follow_each_other() {
        // 2,000 passes of 0..37 items: each item's counter must end at exactly the pass
        // count (an item run twice or skipped, or a late helper taking an item of the next
        // pass, shows here).
        for threads in [1, 2, 3] {
            let mut team = Team::new(threads);
            let counts: Vec<AtomicUsize> = (0..37).map(|_| AtomicUsize::new(0)).collect();
            for pass in 0..2000usize {
                let n = pass % 38;
                team.run(n, &|i| {
                    counts[i].fetch_add(1, Ordering::Relaxed);
                });
            }
            for (i, c) in counts.iter().enumerate() {
                // Item i runs in every pass with n > i: passes p with p % 38 > i.
                let want = (0..2000usize).filter(|p| p % 38 > i).count();
                assert_eq!(
                    c.load(Ordering::Relaxed),
                    want,
                    "{threads} threads, item {i}"
                );
            }
        }
    }

    #[test]
    fn a_panicking_item_panics_the_caller_after_the_pass() {
        let mut team = Team::new(2);
        let r = catch_unwind(AssertUnwindSafe(|| {
            team.run(64, &|i| {
                if i == 40 {
                    panic!("item 40");
                }
            })
        }));
        assert!(r.is_err());
        // The team still works after it.
        let hits = AtomicUsize::new(0);
        team.run(10, &|_| {
            hits.fetch_add(1, Ordering::Relaxed);
        });
        assert_eq!(hits.load(Ordering::Relaxed), 10);
    }

    #[test]
    fn an_idle_team_parks_and_wakes() {
        let mut team = Team::new(2);
        team.run(4, &|_| {});
        // Long enough for the helper to pass its spins and yields and park.
        std::thread::sleep(std::time::Duration::from_millis(50));
        let hits = AtomicUsize::new(0);
        team.run(100, &|_| {
            hits.fetch_add(1, Ordering::Relaxed);
        });
        assert_eq!(hits.load(Ordering::Relaxed), 100);
    }
}
