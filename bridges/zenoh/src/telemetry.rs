//! Telemetry: published off the tick thread, and the monitor's subscriber.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TryRecvError, TrySendError, sync_channel};
use std::thread::JoinHandle;
use std::time::Duration;

use zenoh::Wait;
use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::Subscriber;
use zenoh::qos::CongestionControl;
use zenoh::sample::Sample;

use super::{Keys, TransportError};
use stride_core::wire::Telemetry;

/// Counters of a [`TelemetryPublisher`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TelemetryStats {
    /// Messages handed to the background thread.
    pub queued: u64,
    /// Messages dropped because the queue was full (the tick never waits).
    pub dropped: u64,
    /// Messages zenoh accepted.
    pub published: u64,
    /// zenoh put failures.
    pub failed: u64,
}

#[derive(Default)]
struct Counters {
    queued: AtomicU64,
    dropped: AtomicU64,
    published: AtomicU64,
    failed: AtomicU64,
}

/// Publishes telemetry from a background thread. The tick fills a recycled
/// byte buffer and hands it over a bounded queue; when the queue is full the
/// message is dropped and counted, so the tick never blocks on I/O and never
/// allocates once the buffers have grown.
pub struct TelemetryPublisher {
    to_worker: Option<SyncSender<Vec<u8>>>,
    free: Receiver<Vec<u8>>,
    counters: Arc<Counters>,
    worker: Option<JoinHandle<()>>,
    seq: u64,
}

impl TelemetryPublisher {
    /// Declare the publisher on `keys.telemetry()` with a queue of `depth` messages.
    pub fn declare(session: &zenoh::Session, keys: &Keys, depth: usize) -> Result<Self, TransportError> {
        let depth = depth.max(1);
        let publisher = session
            .declare_publisher(keys.telemetry())
            .congestion_control(CongestionControl::Drop)
            .wait()
            .map_err(TransportError::zenoh)?;
        let (to_worker, from_tick) = sync_channel::<Vec<u8>>(depth);
        let (to_free, free) = sync_channel::<Vec<u8>>(depth + 1);
        for _ in 0..=depth {
            to_free.send(Vec::with_capacity(4096)).expect("pool fits its channel");
        }
        let counters = Arc::new(Counters::default());
        let c = counters.clone();
        let worker = std::thread::Builder::new()
            .name("stride-telemetry".into())
            .spawn(move || {
                while let Ok(buf) = from_tick.recv() {
                    match publisher.put(buf.as_slice()).wait() {
                        Ok(()) => c.published.fetch_add(1, Ordering::Relaxed),
                        Err(_) => c.failed.fetch_add(1, Ordering::Relaxed),
                    };
                    let _ = to_free.try_send(buf);
                }
            })
            .map_err(|e| TransportError::Zenoh(format!("spawn telemetry thread: {e}")))?;
        Ok(Self { to_worker: Some(to_worker), free, counters, worker: Some(worker), seq: 0 })
    }

    /// Hand raw bytes, written by `fill` into a recycled buffer, to the
    /// background thread. Returns false if the message was dropped.
    pub fn publish_with(&mut self, fill: impl FnOnce(&mut Vec<u8>)) -> bool {
        let mut buf = match self.free.try_recv() {
            Ok(b) => b,
            Err(TryRecvError::Empty | TryRecvError::Disconnected) => {
                self.counters.dropped.fetch_add(1, Ordering::Relaxed);
                return false;
            }
        };
        buf.clear();
        fill(&mut buf);
        let Some(tx) = &self.to_worker else {
            return false;
        };
        match tx.try_send(buf) {
            Ok(()) => {
                self.counters.queued.fetch_add(1, Ordering::Relaxed);
                true
            }
            Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => {
                self.counters.dropped.fetch_add(1, Ordering::Relaxed);
                false
            }
        }
    }

    /// Encode and queue a [`Telemetry`] message; its `seq` is set here.
    pub fn publish(&mut self, t: &mut Telemetry) -> bool {
        t.seq = self.seq;
        self.seq += 1;
        self.publish_with(|buf| t.encode_into(buf))
    }

    /// Counters so far.
    pub fn stats(&self) -> TelemetryStats {
        let c = &self.counters;
        TelemetryStats {
            queued: c.queued.load(Ordering::Relaxed),
            dropped: c.dropped.load(Ordering::Relaxed),
            published: c.published.load(Ordering::Relaxed),
            failed: c.failed.load(Ordering::Relaxed),
        }
    }
}

impl Drop for TelemetryPublisher {
    fn drop(&mut self) {
        self.to_worker.take();
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
    }
}

/// The monitor's end: decoded telemetry messages from `telemetry`.
pub struct TelemetrySubscriber {
    sub: Subscriber<FifoChannelHandler<Sample>>,
}

impl TelemetrySubscriber {
    /// Subscribe, keeping up to `capacity` unread messages.
    pub fn declare(session: &zenoh::Session, keys: &Keys, capacity: usize) -> Result<Self, TransportError> {
        Ok(Self { sub: super::fifo_subscriber(session, keys.telemetry(), capacity)? })
    }

    /// Next message, waiting up to `timeout`.
    pub fn recv_timeout(&self, timeout: Duration) -> Result<Telemetry, TransportError> {
        match self.sub.recv_timeout(timeout) {
            Ok(Some(s)) => Ok(Telemetry::decode(&s.payload().to_bytes())?),
            Ok(None) => Err(TransportError::Timeout(timeout)),
            Err(_) => Err(TransportError::Disconnected("telemetry subscriber")),
        }
    }

    /// The newest pending message, discarding older ones; `None` if none.
    pub fn try_latest(&self) -> Result<Option<Telemetry>, TransportError> {
        let mut last = None;
        while let Ok(Some(s)) = self.sub.try_recv() {
            last = Some(s);
        }
        match last {
            Some(s) => Ok(Some(Telemetry::decode(&s.payload().to_bytes())?)),
            None => Ok(None),
        }
    }
}
