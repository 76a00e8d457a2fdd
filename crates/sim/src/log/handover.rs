//! The hand-over of record batches from a run to its log's writing thread.
//!
//! The run queues batches; the writing thread sleeps until one is queued, then writes it with
//! the writer. At the end the run closes the hand-over and takes the writer itself, with every
//! batch the thread had not yet taken: the run writes those and the file's end on its own
//! thread, instead of waking the writing thread and then waiting to be woken by it. On a
//! virtual machine each of those wake-ups takes an interrupt to the other processor, and they
//! were most of what the end of a logged run cost. Nothing here spins or naps: each side
//! sleeps on a condition variable until the other has done something.
//!
//! Order is kept by one rule, in [`Handover::serve`]: the writing thread takes the writer
//! before it lets go of the queue it has just taken a batch from. A batch is therefore never
//! off the queue without the writer held for it, so whoever holds the queue knows that every
//! batch already taken from it is being written by the writer's holder, who lets the writer go
//! only once it is written. [`Handover::close`] relies on that: it takes the rest of the queue,
//! then waits for the writer, and so writes after the writing thread's last batch, never
//! before it or beside it.

use std::collections::VecDeque;
use std::sync::{Condvar, Mutex, MutexGuard, PoisonError};

/// A queue of batches of `T` between one run and one writing thread, and the writer `W` that
/// writes them.
pub(crate) struct Handover<T, W> {
    queue: Mutex<Queue<T>>,
    /// Signalled when a batch is queued or the hand-over is closed (the writing thread waits).
    work: Condvar,
    /// Signalled when a batch is taken from a full queue (the run waits).
    room: Condvar,
    writer: Mutex<W>,
    /// Batches that may wait before the run waits for the writing thread.
    capacity: usize,
    /// Called by the writing thread between its taking the writer and its letting go of the
    /// queue (see [`Handover::serve`]), so that a test can close the hand-over at that instant.
    #[cfg(test)]
    in_window: Option<WindowHook<T, W>>,
}

/// What [`Handover::serve`] calls inside its window, in tests.
#[cfg(test)]
type WindowHook<T, W> = Box<dyn Fn(&Handover<T, W>) + Send + Sync>;

struct Queue<T> {
    batches: VecDeque<Vec<T>>,
    /// Emptied batches, to be filled again: after the first few the run allocates nothing for
    /// its log (a buffer freed by the other thread would take the allocator's lock that the
    /// run's own allocations need).
    empties: Vec<Vec<T>>,
    closed: bool,
    /// The writing thread is asleep on `work` (so a batch needs a wake-up, and only then).
    writer_asleep: bool,
    /// The run is asleep on `room`.
    run_asleep: bool,
}

/// The writer, or `None` if a thread panicked while holding it (what it was writing is then
/// unknown, so nothing more may be written).
pub(crate) type WriterGuard<'a, W> = Option<MutexGuard<'a, W>>;

impl<T, W> Handover<T, W> {
    /// A hand-over to `writer` in which up to `capacity` batches may wait.
    pub(crate) fn new(writer: W, capacity: usize) -> Self {
        Self {
            queue: Mutex::new(Queue {
                batches: VecDeque::with_capacity(capacity),
                empties: Vec::new(),
                closed: false,
                writer_asleep: false,
                run_asleep: false,
            }),
            work: Condvar::new(),
            room: Condvar::new(),
            writer: Mutex::new(writer),
            capacity: capacity.max(1),
            #[cfg(test)]
            in_window: None,
        }
    }

    /// The queue; it is never left inconsistent (nothing in a queue operation panics), so a
    /// panic elsewhere does not make it unusable.
    fn queue(&self) -> MutexGuard<'_, Queue<T>> {
        self.queue.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Queues `batch` for the writing thread, waiting while the queue is full, and returns an
    /// emptied batch to fill next, if one has come back. After [`Handover::close`] the batch
    /// is dropped.
    pub(crate) fn hand_over(&self, batch: Vec<T>) -> Option<Vec<T>> {
        let mut queue = self.queue();
        while queue.batches.len() >= self.capacity && !queue.closed {
            queue.run_asleep = true;
            queue = self.room.wait(queue).unwrap_or_else(PoisonError::into_inner);
            queue.run_asleep = false;
        }
        if queue.closed {
            return None;
        }
        queue.batches.push_back(batch);
        if queue.writer_asleep {
            self.work.notify_one();
        }
        queue.empties.pop()
    }

    /// The writing thread's loop: sleeps until a batch is queued, then hands it to `write`
    /// with the writer held, until the hand-over is closed.
    pub(crate) fn serve(&self, mut write: impl FnMut(&mut W, &mut Vec<T>)) {
        let mut queue = self.queue();
        loop {
            while queue.batches.is_empty() && !queue.closed {
                queue.writer_asleep = true;
                queue = self.work.wait(queue).unwrap_or_else(PoisonError::into_inner);
                queue.writer_asleep = false;
            }
            if queue.closed {
                return;
            }
            let Some(mut batch) = queue.batches.pop_front() else { continue };
            if queue.run_asleep {
                self.room.notify_one();
            }
            // The order invariant (see the module doc): the writer is taken before the queue is
            // let go. Let go first, and a run closing in between would take the rest of the
            // queue and the still free writer, and write the rest (for the recorder, and the
            // file's end) before this batch, which would then come out of order, or be lost
            // after the end. `close` may take the two in either order; this may not.
            let Ok(mut writer) = self.writer.lock() else { return };
            #[cfg(test)]
            if let Some(hook) = &self.in_window {
                hook(self);
            }
            drop(queue);
            write(&mut writer, &mut batch);
            drop(writer);
            batch.clear();
            queue = self.queue();
            queue.empties.push(batch);
        }
    }

    /// Closes the hand-over and returns the writer, once the writing thread has written what it
    /// had taken, with the batches it had not taken, in order, for the caller to write or drop.
    /// The writing thread ends at its next wake-up; nothing waits for it.
    pub(crate) fn close(&self) -> (WriterGuard<'_, W>, VecDeque<Vec<T>>) {
        let mut queue = self.queue();
        queue.closed = true;
        let rest = std::mem::take(&mut queue.batches);
        if queue.writer_asleep {
            self.work.notify_one();
        }
        if queue.run_asleep {
            self.room.notify_one();
        }
        // Letting the queue go before waiting for the writer is safe only because of the rule in
        // `serve`: any batch the writing thread took before `closed` was set, it took with the
        // writer, which it holds until that batch is written; none can be taken after.
        drop(queue);
        (self.writer.lock().ok(), rest)
    }

    /// The writer, once the writing thread has finished the batch it is writing (to read its
    /// state, for example its first error).
    pub(crate) fn writer(&self) -> WriterGuard<'_, W> {
        self.writer.lock().ok()
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, Ordering};

    use super::Handover;

    /// Whatever the moment the run closes it, every batch is written once, in order: those the
    /// writing thread took by it, the rest by the run.
    #[test]
    fn every_batch_is_written_once_in_order_by_one_side_or_the_other() {
        for batches in [0_u32, 1, 3, 50, 400] {
            let handover = Arc::new(Handover::new(Vec::<u32>::new(), 4));
            let thread = {
                let handover = Arc::clone(&handover);
                std::thread::spawn(move || handover.serve(|written, batch| written.append(batch)))
            };
            let mut next = 0;
            for _ in 0..batches {
                let batch: Vec<u32> = (next..next + 7).collect();
                next += 7;
                handover.hand_over(batch);
            }
            let (writer, rest) = handover.close();
            let mut written = writer.expect("no thread panicked");
            for mut batch in rest {
                written.append(&mut batch);
            }
            assert_eq!(*written, (0..next).collect::<Vec<_>>(), "{batches} batches");
            drop(written);
            thread.join().expect("the writing thread ends once closed");
            assert!(handover.hand_over(vec![1]).is_none(), "a closed hand-over takes nothing");
        }
    }

    /// Issue #37: the run closes at the instant the writing thread has taken a batch from the
    /// queue and is between its two steps, taking the writer and letting the queue go. If the
    /// queue is free there (the steps swapped), the hook closes there, as a run would, and
    /// writes the rest; the writing thread then writes its batch after them. In the right order
    /// the queue is still held there, a closer would wait for it, and the test closes after.
    /// Either way every batch must come out once, in order.
    #[test]
    fn a_close_inside_the_window_between_writer_and_queue_keeps_the_order() {
        let closed_in_window = Arc::new(AtomicBool::new(false));
        let hook_done = Arc::new(AtomicBool::new(false));
        let mut handover = Handover::new(Vec::<u32>::new(), 4);
        handover.in_window = Some({
            let (closed_in_window, hook_done) = (Arc::clone(&closed_in_window), Arc::clone(&hook_done));
            Box::new(move |handover: &Handover<u32, Vec<u32>>| {
                if hook_done.load(Ordering::SeqCst) {
                    return;
                }
                close_inside(handover, &closed_in_window);
                hook_done.store(true, Ordering::SeqCst);
            })
        });
        let handover = Arc::new(handover);
        // Queued before the thread starts: it takes the first batch with two still queued.
        for first in [0_u32, 7, 14] {
            handover.hand_over((first..first + 7).collect());
        }
        let thread = {
            let handover = Arc::clone(&handover);
            std::thread::spawn(move || handover.serve(|written, batch| written.append(batch)))
        };
        // The run closes once the writing thread has been through the window with its first
        // batch (closing there, or not, with the steps swapped or not).
        while !hook_done.load(Ordering::SeqCst) {
            std::thread::yield_now();
        }
        let (writer, rest) = handover.close();
        let mut written = writer.expect("no thread panicked");
        for mut batch in rest {
            written.append(&mut batch);
        }
        drop(written);
        thread.join().expect("the writing thread ends once closed");
        let written = handover.writer().expect("no thread panicked").clone();
        let closed_in_window = closed_in_window.load(Ordering::SeqCst);
        assert_eq!(
            written,
            (0..21).collect::<Vec<_>>(),
            "every batch once, in order (closed inside the window: {closed_in_window})"
        );
    }

    /// Closes `handover` and writes the rest with its writer, as the run does, if the queue is
    /// free at this instant; called by the writing thread inside its window. Nothing else holds
    /// the queue then (the run is waiting for the hook to be done), so it is free exactly if
    /// the writing thread has let it go already.
    fn close_inside(handover: &Handover<u32, Vec<u32>>, closed_in_window: &AtomicBool) {
        let Ok(queue) = handover.queue.try_lock() else { return };
        drop(queue);
        let (writer, rest) = handover.close();
        let mut written = writer.expect("no thread panicked");
        for mut batch in rest {
            written.append(&mut batch);
        }
        closed_in_window.store(true, Ordering::SeqCst);
    }

    /// A full queue makes the run wait for the writing thread, which then takes from it.
    #[test]
    fn a_full_queue_waits_for_the_writing_thread() {
        let handover = Arc::new(Handover::new(0_usize, 1));
        let thread = {
            let handover = Arc::clone(&handover);
            std::thread::spawn(move || {
                handover.serve(|count, batch: &mut Vec<u8>| {
                    std::thread::sleep(std::time::Duration::from_millis(1));
                    *count += batch.len();
                })
            })
        };
        for _ in 0..20 {
            handover.hand_over(vec![0; 3]);
        }
        let (count, rest) = handover.close();
        assert!(rest.len() <= 1, "at most the capacity waits: {}", rest.len());
        assert_eq!(*count.unwrap() + 3 * rest.len(), 60);
        thread.join().unwrap();
    }
}
