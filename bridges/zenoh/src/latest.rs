//! A bounded, allocation-free hand-off from a zenoh callback thread to the
//! controller's tick: a fixed pool of reusable slots, a FIFO of filled slots
//! (oldest overwritten when full), and a condition variable.

use std::collections::VecDeque;
use std::sync::{Condvar, Mutex};
use std::time::{Duration, Instant};

pub(crate) struct Filled<T, E> {
    pub value: T,
    pub error: Option<E>,
}

struct Inner<T, E> {
    filled: VecDeque<Filled<T, E>>,
    free: Vec<T>,
    overwritten: u64,
    closed: bool,
}

/// Bounded queue whose producer decodes in place into pooled slots.
pub(crate) struct SlotQueue<T, E> {
    inner: Mutex<Inner<T, E>>,
    cv: Condvar,
    capacity: usize,
}

impl<T: Default, E> SlotQueue<T, E> {
    pub fn new(capacity: usize) -> Self {
        let capacity = capacity.max(1);
        Self {
            inner: Mutex::new(Inner {
                filled: VecDeque::with_capacity(capacity),
                free: (0..capacity + 1).map(|_| T::default()).collect(),
                overwritten: 0,
                closed: false,
            }),
            cv: Condvar::new(),
            capacity,
        }
    }

    /// Producer: fill a slot with `fill` (which may fail) and enqueue it.
    /// When the queue is full the oldest entry is overwritten.
    pub fn push_with(&self, fill: impl FnOnce(&mut T) -> Result<(), E>) {
        let mut g = self.inner.lock().unwrap_or_else(|p| p.into_inner());
        let mut slot = match g.free.pop() {
            Some(s) => s,
            None => {
                g.overwritten += 1;
                g.filled.pop_front().map(|f| f.value).unwrap_or_default()
            }
        };
        let error = fill(&mut slot).err();
        if g.filled.len() >= self.capacity
            && let Some(old) = g.filled.pop_front()
        {
            g.overwritten += 1;
            g.free.push(old.value);
        }
        g.filled.push_back(Filled { value: slot, error });
        drop(g);
        self.cv.notify_one();
    }

    /// Consumer: wait up to `timeout` for at least one entry, then take the
    /// newest, recycling older ones. The newest slot is swapped with `out`
    /// (so `out`'s old buffers go back into the pool). Returns the number of
    /// older entries skipped and the newest entry's error, if any.
    pub fn take_latest(&self, out: &mut T, timeout: Duration) -> Option<(usize, Option<E>)> {
        let deadline = Instant::now() + timeout;
        let mut g = self.inner.lock().unwrap_or_else(|p| p.into_inner());
        while g.filled.is_empty() && !g.closed {
            let now = Instant::now();
            if now >= deadline {
                return None;
            }
            g = self.cv.wait_timeout(g, deadline - now).unwrap_or_else(|p| p.into_inner()).0;
        }
        let mut newest = g.filled.pop_back()?;
        let mut skipped = 0;
        while let Some(old) = g.filled.pop_front() {
            skipped += 1;
            g.free.push(old.value);
        }
        std::mem::swap(out, &mut newest.value);
        g.free.push(newest.value);
        Some((skipped, newest.error))
    }

    pub fn overwritten(&self) -> u64 {
        self.inner.lock().unwrap_or_else(|p| p.into_inner()).overwritten
    }

    pub fn close(&self) {
        self.inner.lock().unwrap_or_else(|p| p.into_inner()).closed = true;
        self.cv.notify_all();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn newest_wins_and_slots_recycle() {
        let q: SlotQueue<Vec<u8>, ()> = SlotQueue::new(2);
        for i in 0..5u8 {
            q.push_with(|v| {
                v.clear();
                v.push(i);
                Ok(())
            });
        }
        let mut out = Vec::new();
        let (skipped, err) = q.take_latest(&mut out, Duration::ZERO).unwrap();
        assert_eq!(out, [4]);
        assert_eq!(skipped, 1);
        assert!(err.is_none());
        assert!(q.take_latest(&mut out, Duration::from_millis(1)).is_none());
        assert_eq!(q.overwritten(), 3);
    }
}
