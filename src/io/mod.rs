//! Files (SPEC §9): demo-set JSON, demo CSV, observation logs and case files.

pub mod case;
pub mod csv;
pub mod demo_set;
pub(crate) mod document;
pub mod file;
pub(crate) mod load;

/// A reader that gives its bytes, then fails as a disk would (EIO): the loaders' tests of
/// a read failure part-way through a file.
#[cfg(test)]
pub(crate) struct FailsMidway(pub(crate) &'static [u8]);

#[cfg(test)]
impl std::io::Read for FailsMidway {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        if self.0.is_empty() {
            return Err(std::io::Error::from_raw_os_error(5));
        }
        let n = self.0.len().min(buf.len());
        buf[..n].copy_from_slice(&self.0[..n]);
        self.0 = &self.0[n..];
        Ok(n)
    }
}
