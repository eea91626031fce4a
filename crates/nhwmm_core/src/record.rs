//! Columnar time series: one `Vec<f64>` per signal, reserved once (fallibly, within a limit:
//! [`Record::reserve`]), filled without allocation.

/// A recorded signal: name, shape of one sample, and the samples back to back (row-major).
#[derive(Debug, Clone, PartialEq)]
pub struct Signal {
    pub name: String,
    pub shape: Vec<usize>,
    pub data: Vec<f64>,
}

impl Signal {
    /// Values per sample.
    pub fn width(&self) -> usize {
        self.shape.iter().product()
    }
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.data.len() / self.width().max(1)
    }
    /// No samples?
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }
}

/// A set of signals recorded together.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Record {
    pub signals: Vec<Signal>,
    capacity: usize,
}

/// Index of a signal in its [`Record`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SignalId(usize);

impl Record {
    /// An empty record that will hold `capacity` samples of each signal.
    pub fn new(capacity: usize) -> Self {
        Record {
            signals: Vec::new(),
            capacity,
        }
    }

    /// Declares a signal with the given sample shape (storage comes with [`reserve`](Self::reserve)).
    pub fn add(&mut self, name: &str, shape: &[usize]) -> SignalId {
        self.signals.push(Signal {
            name: name.to_string(),
            shape: shape.to_vec(),
            data: Vec::new(),
        });
        SignalId(self.signals.len() - 1)
    }

    /// Bytes the declared signals take at full capacity.
    pub fn bytes(&self) -> u64 {
        let width: u64 = self.signals.iter().map(|s| s.width() as u64).sum();
        width.saturating_mul(self.capacity as u64).saturating_mul(8)
    }

    /// Reserves every signal's storage, refusing (before allocating) a record above `limit`
    /// bytes or one the allocator cannot give; errors name the size and `remedy`.
    pub fn reserve(&mut self, limit: u64, remedy: &str) -> crate::Result<()> {
        crate::memory::check("the record", self.bytes(), limit, remedy)?;
        let cap = self.capacity;
        for s in &mut self.signals {
            let n = s.width().saturating_mul(cap);
            crate::memory::try_reserve(&mut s.data, n, "the record", remedy)?;
        }
        Ok(())
    }

    /// Starts faulting in the reserved storage on a second thread ([`crate::memory::Prefault`]);
    /// keep the value while the record is filled.
    pub fn prefault(&mut self) -> crate::memory::Prefault {
        let ranges = self
            .signals
            .iter_mut()
            .map(|s| crate::memory::spare_range(&mut s.data))
            .collect();
        crate::memory::Prefault::start(ranges)
    }

    /// Appends one sample, or one agent's part of a sample of an (N, ...) signal (the agents
    /// pushed in order): `values` is the signal's width or a divisor of it.
    #[inline]
    pub fn push(&mut self, id: SignalId, values: &[f64]) {
        let s = &mut self.signals[id.0];
        debug_assert!(
            values.len() <= s.width() && s.width().is_multiple_of(values.len().max(1)),
            "signal {}: a push of {} values into samples of {}",
            s.name,
            values.len(),
            s.width()
        );
        s.data.extend_from_slice(values);
    }

    /// Appends one scalar sample.
    #[inline]
    pub fn push1(&mut self, id: SignalId, value: f64) {
        self.signals[id.0].data.push(value);
    }

    /// A signal by name.
    pub fn get(&self, name: &str) -> Option<&Signal> {
        self.signals.iter().find(|s| s.name == name)
    }

    /// Number of samples recorded (of the first signal).
    pub fn len(&self) -> usize {
        self.signals.first().map_or(0, |s| s.len())
    }

    /// Nothing recorded?
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Drops the last samples so every signal has `n` samples.
    pub fn truncate(&mut self, n: usize) {
        for s in &mut self.signals {
            let w = s.width();
            s.data.truncate(n * w);
        }
    }
}
