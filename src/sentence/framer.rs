//! TODO: byte framer
/// Counters of what the framer dropped.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FramerStats {
    pub sentences: u64,
    pub garbage_bytes: u64,
    pub overlong: u64,
    pub bad_bytes: u64,
    pub partial: u64,
}

pub struct Framer {}

impl Framer {
    pub const DEFAULT_MAX_LEN: usize = 160;
    pub fn new(max_len: usize) -> Self {
        let _ = max_len;
        Framer {}
    }
    pub fn push(&mut self, bytes: &[u8], mut f: impl FnMut(&[u8])) {
        let _ = (bytes, &mut f);
        unimplemented!()
    }
    pub fn reset(&mut self) {}
    pub fn stats(&self) -> &FramerStats {
        unimplemented!()
    }
}
