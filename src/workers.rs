//! The worker threads of a replay with `threads` ≥ 2 (SPEC §8): a persistent pool that
//! runs one pass of the tracker over its blocks, every block on exactly one thread, the
//! calling thread taking part. Handing a pass over allocates nothing (a mutex, two
//! condition variables and an atomic counter), so a real-time loop can step with
//! several threads.

use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;

/// The work of one pass: called once with every index in 0..tasks.
type Job = dyn Fn(usize) + Sync;

/// A job whose lifetime has been erased; see [`Workers::run`] for why that is sound.
#[derive(Clone, Copy)]
struct JobPtr(*const Job);

// SAFETY: the job is `Sync`, and the pointer is used only while `Workers::run`,
// which owns the reference, waits for every worker to be done with it.
unsafe impl Send for JobPtr {}

struct State {
    /// Incremented for every pass; a worker runs each generation once.
    generation: u64,
    job: Option<JobPtr>,
    tasks: usize,
    /// Workers that have not finished the current pass.
    busy: usize,
    panicked: bool,
    shutdown: bool,
}

struct Shared {
    state: Mutex<State>,
    start: Condvar,
    done: Condvar,
    /// The next task index to take.
    next: AtomicUsize,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, State> {
        // No code panics while holding the lock; recover the state if it ever did.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Takes tasks until none is left.
    fn drain(&self, tasks: usize, job: &(dyn Fn(usize) + Sync + '_)) {
        loop {
            let i = self.next.fetch_add(1, Ordering::Relaxed);
            if i >= tasks {
                return;
            }
            job(i);
        }
    }
}

/// `threads − 1` background threads; with the caller, `threads` run each pass.
pub struct Workers {
    shared: Arc<Shared>,
    handles: Vec<JoinHandle<()>>,
    /// One pass at a time (replays cloned from one another share their workers).
    pass: Mutex<()>,
}

impl std::fmt::Debug for Workers {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Workers")
            .field("threads", &self.threads())
            .finish()
    }
}

impl Workers {
    /// Starts `threads − 1` worker threads named `btr-replay-K` and returns once every
    /// one of them is waiting for work, so that what a thread allocates as it starts
    /// is done before the first step.
    pub fn new(threads: usize) -> std::io::Result<Workers> {
        let shared = Arc::new(Shared {
            state: Mutex::new(State {
                generation: 0,
                job: None,
                tasks: 0,
                busy: 0,
                panicked: false,
                shutdown: false,
            }),
            start: Condvar::new(),
            done: Condvar::new(),
            next: AtomicUsize::new(0),
        });
        let mut workers = Workers {
            shared,
            handles: Vec::new(),
            pass: Mutex::new(()),
        };
        for k in 1..threads.max(1) {
            let shared = Arc::clone(&workers.shared);
            let handle = std::thread::Builder::new()
                .name(format!("btr-replay-{k}"))
                .spawn(move || work(&shared))?; // on error, drop stops those started
            workers.handles.push(handle);
        }
        workers.run(0, &|_| {}); // every worker has run its loop once
        Ok(workers)
    }

    /// Threads taking part in a pass, the caller included.
    pub fn threads(&self) -> usize {
        self.handles.len() + 1
    }

    /// Calls `f` on every item, each on one thread, and returns when all are done.
    pub fn for_each_mut<T: Send>(&self, items: &mut [T], f: impl Fn(&mut T) + Sync) {
        struct Items<T>(*mut T);
        // SAFETY: each index is handed out once (`run`), so the `&mut` are disjoint.
        unsafe impl<T: Send> Sync for Items<T> {}
        let base = Items(items.as_mut_ptr());
        let base = &base;
        self.run(items.len(), &|i| {
            // SAFETY: i < items.len(), taken by exactly one thread, during `run`.
            f(unsafe { &mut *base.0.add(i) })
        });
    }

    /// Calls `job(i)` once for every i in 0..tasks, spread over the threads.
    pub fn run(&self, tasks: usize, job: &(dyn Fn(usize) + Sync + '_)) {
        let _pass = self.pass.lock().unwrap_or_else(|e| e.into_inner());
        // SAFETY: erasing the lifetime is sound because the workers use the pointer
        // only until they have decremented `busy`, and this call returns only once
        // `busy` is back to 0 and the job has been taken out of the state.
        let ptr = JobPtr(unsafe {
            std::mem::transmute::<&(dyn Fn(usize) + Sync + '_), &'static Job>(job)
        });
        self.shared.next.store(0, Ordering::Relaxed);
        {
            let mut state = self.shared.lock();
            state.generation += 1;
            state.job = Some(ptr);
            state.tasks = tasks;
            state.busy = self.handles.len();
        }
        self.shared.start.notify_all();
        let mine = catch_unwind(AssertUnwindSafe(|| self.shared.drain(tasks, job)));
        let mut state = self.shared.lock();
        while state.busy > 0 {
            state = self
                .shared
                .done
                .wait(state)
                .unwrap_or_else(|e| e.into_inner());
        }
        state.job = None;
        let theirs = std::mem::take(&mut state.panicked);
        drop(state);
        if let Err(payload) = mine {
            resume_unwind(payload);
        }
        assert!(!theirs, "a btr worker thread panicked");
    }
}

/// A worker: wait for a new pass, take tasks, report done; until shut down.
fn work(shared: &Shared) {
    let mut seen = 0;
    loop {
        let (job, tasks) = {
            let mut state = shared.lock();
            while state.generation == seen && !state.shutdown {
                state = shared.start.wait(state).unwrap_or_else(|e| e.into_inner());
            }
            if state.shutdown {
                return;
            }
            seen = state.generation;
            (state.job.expect("a pass has a job"), state.tasks)
        };
        // SAFETY: `run` keeps the job alive until this worker has decremented `busy`.
        let job = unsafe { &*job.0 };
        let result = catch_unwind(AssertUnwindSafe(|| shared.drain(tasks, job)));
        let mut state = shared.lock();
        state.panicked |= result.is_err();
        state.busy -= 1;
        if state.busy == 0 {
            shared.done.notify_one();
        }
    }
}

impl Drop for Workers {
    fn drop(&mut self) {
        self.shared.lock().shutdown = true;
        self.shared.start.notify_all();
        for handle in self.handles.drain(..) {
            let _ = handle.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_item_is_visited_once_per_pass() {
        let workers = Workers::new(3).unwrap();
        assert_eq!(workers.threads(), 3);
        let mut items = vec![0u32; 101];
        for _ in 0..500 {
            workers.for_each_mut(&mut items, |v| *v += 1);
        }
        assert!(items.iter().all(|&v| v == 500));
        workers.for_each_mut(&mut [] as &mut [u32], |v| *v += 1); // no tasks
    }

    #[test]
    fn a_panic_in_a_pass_reaches_the_caller_and_the_pool_keeps_working() {
        let workers = Workers::new(2).unwrap();
        let mut items = vec![0u32; 16];
        let result = catch_unwind(AssertUnwindSafe(|| {
            workers.for_each_mut(&mut items, |v| {
                *v += 1;
                if *v == 1 {
                    panic!("task failed");
                }
            })
        }));
        assert!(result.is_err());
        let mut again = vec![0u32; 16];
        workers.for_each_mut(&mut again, |v| *v += 1);
        assert!(again.iter().all(|&v| v == 1));
    }

    #[test]
    fn one_thread_runs_on_the_caller() {
        let workers = Workers::new(1).unwrap();
        let caller = std::thread::current().id();
        let mut items = vec![None; 4];
        workers.for_each_mut(&mut items, |v| *v = Some(std::thread::current().id()));
        assert!(items.iter().all(|&v| v == Some(caller)));
    }
}
