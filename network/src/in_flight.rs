//! The packets in flight on one link, earliest due first (ties: first sent first).
//!
//! A binary heap orders them in general (random delays, reordering, duplication). But on most
//! links packets enter in the order they leave: a constant delay without reordering or
//! duplication gives every packet a due time no earlier than the one before. Such packets, up
//! to [`INLINE`] at once, stay inline in the link, in order, and the heap (a block of its own
//! on the heap, a cache miss per link and step in a simulation of many links) is not touched.
//! A packet that would leave before the last one queued moves them all into the heap, which
//! then holds everything until it is empty again: the order handed out is the heap's in every
//! case.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::packet::WavePacket;

/// Packets kept inline while they enter in due order: a link of one period's delay holds one
/// at a time (sent at `t_k`, delivered at `t_k+1` before the next is sent).
pub(crate) const INLINE: usize = 2;

/// One packet on its way, with its due time and energy.
#[derive(Clone, Copy, Debug)]
pub(crate) struct InFlight {
    pub due_s: f64,
    /// The link's count of packets pushed: sent earlier, smaller.
    pub order: u64,
    pub energy_j: f64,
    pub copy: bool,
    pub packet: WavePacket,
}

impl PartialEq for InFlight {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl Eq for InFlight {}
impl PartialOrd for InFlight {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for InFlight {
    // Reversed: BinaryHeap is a max-heap, we want the earliest due (then the first sent) on top.
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .due_s
            .total_cmp(&self.due_s)
            .then_with(|| other.order.cmp(&self.order))
    }
}

/// The queue: `inline_len` packets in due order in the ring `inline` from `inline_head` while
/// `heap` is empty, else everything in `heap`. `repr(C)`, the inline packets last: the link
/// prefetches only what comes before them ([`InFlightQueue::HEADER_BYTES`]).
#[derive(Clone, Debug)]
#[repr(C)]
pub(crate) struct InFlightQueue {
    inline_head: usize,
    inline_len: usize,
    heap: BinaryHeap<InFlight>,
    inline: [Option<InFlight>; INLINE],
}

impl InFlightQueue {
    /// Bytes before the inline packets: what [`InFlightQueue::len`] reads.
    pub const HEADER_BYTES: usize = std::mem::offset_of!(InFlightQueue, inline);

    pub fn new() -> Self {
        Self {
            inline: [None; INLINE],
            inline_head: 0,
            inline_len: 0,
            heap: BinaryHeap::new(),
        }
    }

    /// Packets queued.
    pub fn len(&self) -> usize {
        self.inline_len + self.heap.len()
    }

    /// Makes room in the heap for `total` packets, so that no push up to that many allocates.
    pub fn reserve_total(&mut self, total: usize) {
        self.heap
            .reserve_exact(total.saturating_sub(self.heap.len()));
    }

    /// Queues `item`, whose `order` is larger than every queued one's. `grow(heap_len)` says
    /// how many slots to add when the heap is full (the link's growth policy).
    pub fn push(&mut self, item: InFlight, grow: impl Fn(usize) -> usize) {
        if self.heap.is_empty() {
            let slot = |i: usize| (self.inline_head + i) % INLINE;
            let in_order = match self.inline_len {
                0 => true,
                n => self.inline[slot(n - 1)].is_some_and(|last| item <= last),
            };
            if in_order && self.inline_len < INLINE {
                self.inline[slot(self.inline_len)] = Some(item);
                self.inline_len += 1;
                return;
            }
            // Out of order, or more than the inline slots: everything into the heap.
            for i in 0..self.inline_len {
                if let Some(queued) = self.inline[(self.inline_head + i) % INLINE].take() {
                    Self::heap_push(&mut self.heap, queued, &grow);
                }
            }
            self.inline_len = 0;
        }
        Self::heap_push(&mut self.heap, item, &grow);
    }

    fn heap_push(heap: &mut BinaryHeap<InFlight>, item: InFlight, grow: &impl Fn(usize) -> usize) {
        if heap.len() == heap.capacity() {
            heap.reserve_exact(grow(heap.len()));
        }
        heap.push(item);
    }

    /// The packet due first.
    pub fn peek(&self) -> Option<&InFlight> {
        if self.inline_len > 0 {
            self.inline[self.inline_head].as_ref()
        } else {
            self.heap.peek()
        }
    }

    /// Takes the packet due first.
    pub fn pop(&mut self) -> Option<InFlight> {
        if self.inline_len == 0 {
            return self.heap.pop();
        }
        let first = self.inline[self.inline_head].take();
        self.inline_head = (self.inline_head + 1) % INLINE;
        self.inline_len -= 1;
        first
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::packet::PayloadKind;

    fn item(due_s: f64, order: u64) -> InFlight {
        InFlight {
            due_s,
            order,
            energy_j: 0.0,
            copy: false,
            packet: WavePacket::new(PayloadKind::Wave, 0, 0, order, 0.0, &[0.0, 0.0], 0.0),
        }
    }

    /// Pushes and pops mixed, in order and out of order: the queue hands out exactly what a
    /// binary heap of the same packets does.
    #[test]
    fn the_queue_hands_out_what_a_heap_does() {
        let (mut queue, mut heap) = (InFlightQueue::new(), BinaryHeap::new());
        // A deterministic mix: mostly increasing due times, now and then an earlier one, and
        // pops of one or two between pushes.
        let mut state = 12345u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            state >> 33
        };
        let mut t = 0.0;
        for order in 1..2000u64 {
            t += 1e-3;
            let due = if next() % 7 == 0 {
                t - 5e-3 * (next() % 4) as f64
            } else {
                t + 1e-3
            };
            queue.push(item(due, order), |len| len.max(1));
            heap.push(item(due, order));
            for _ in 0..next() % 3 {
                let (a, b) = (queue.pop(), heap.pop());
                assert_eq!(a.map(|x| x.order), b.map(|x| x.order));
            }
            assert_eq!(queue.len(), heap.len());
            assert_eq!(queue.peek().map(|x| x.order), heap.peek().map(|x| x.order));
        }
        while let Some(b) = heap.pop() {
            assert_eq!(queue.pop().map(|x| x.order), Some(b.order));
        }
        assert!(queue.pop().is_none());
    }
}
