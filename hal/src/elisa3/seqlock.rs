//! A single-writer sequence lock over a few 64-bit words: the radio thread publishes, control
//! threads read without a lock and without allocation (readers retry while a write is under way).

use std::sync::atomic::{fence, AtomicU32, AtomicU64, Ordering};

pub(crate) struct SeqWords<const W: usize> {
    seq: AtomicU32,
    words: [AtomicU64; W],
}

impl<const W: usize> SeqWords<W> {
    pub(crate) fn new() -> Self {
        SeqWords {
            seq: AtomicU32::new(0),
            words: std::array::from_fn(|_| AtomicU64::new(0)),
        }
    }

    /// Publish. Only one thread may write.
    pub(crate) fn write(&self, values: &[u64; W]) {
        let s = self.seq.load(Ordering::Relaxed);
        self.seq.store(s.wrapping_add(1), Ordering::Relaxed);
        fence(Ordering::Release);
        for (w, v) in self.words.iter().zip(values) {
            w.store(*v, Ordering::Relaxed);
        }
        self.seq.store(s.wrapping_add(2), Ordering::Release);
    }

    /// A consistent snapshot.
    pub(crate) fn read(&self) -> [u64; W] {
        loop {
            let s1 = self.seq.load(Ordering::Acquire);
            if s1 & 1 == 1 {
                std::hint::spin_loop();
                continue;
            }
            let out: [u64; W] = std::array::from_fn(|i| self.words[i].load(Ordering::Relaxed));
            fence(Ordering::Acquire);
            if self.seq.load(Ordering::Relaxed) == s1 {
                return out;
            }
        }
    }
}
