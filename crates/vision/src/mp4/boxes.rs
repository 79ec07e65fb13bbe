//! ISO BMFF boxes: a bounds-checked big-endian cursor and the children of a container, every
//! size checked against the box that holds it.

use crate::VisionError;

pub(super) fn fourcc(k: &[u8; 4]) -> String {
    k.iter()
        .map(|&b| if b.is_ascii_graphic() { b as char } else { '?' })
        .collect()
}

pub(super) fn bad(what: &str) -> VisionError {
    VisionError::Malformed(what.to_string())
}

/// A bounds-checked big-endian cursor.
pub(super) struct Cur<'a> {
    b: &'a [u8],
    p: usize,
    what: &'static str,
}

impl<'a> Cur<'a> {
    pub(super) fn new(b: &'a [u8], what: &'static str) -> Self {
        Cur { b, p: 0, what }
    }
    pub(super) fn take(&mut self, n: usize) -> Result<&'a [u8], VisionError> {
        let end = self.p.checked_add(n).filter(|&e| e <= self.b.len());
        let Some(end) = end else {
            return Err(VisionError::Malformed(format!(
                "the '{}' box is shorter than its contents say",
                self.what
            )));
        };
        let s = &self.b[self.p..end];
        self.p = end;
        Ok(s)
    }
    pub(super) fn u8(&mut self) -> Result<u8, VisionError> {
        Ok(self.take(1)?[0])
    }
    pub(super) fn u16(&mut self) -> Result<u16, VisionError> {
        let s = self.take(2)?;
        Ok(u16::from_be_bytes([s[0], s[1]]))
    }
    pub(super) fn u32(&mut self) -> Result<u32, VisionError> {
        let s = self.take(4)?;
        Ok(u32::from_be_bytes([s[0], s[1], s[2], s[3]]))
    }
    pub(super) fn u64(&mut self) -> Result<u64, VisionError> {
        let s = self.take(8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(s);
        Ok(u64::from_be_bytes(a))
    }
    /// What is left, unread.
    pub(super) fn rest(&self) -> &'a [u8] {
        &self.b[self.p..]
    }
    pub(super) fn left(&self) -> usize {
        self.b.len() - self.p
    }
    /// A table of `n` entries of `size` bytes must fit in what is left: no allocation
    /// larger than the box itself.
    pub(super) fn count(&mut self, size: usize) -> Result<usize, VisionError> {
        let n = self.u32()? as usize;
        if n.saturating_mul(size) > self.left() {
            return Err(VisionError::Malformed(format!(
                "the '{}' box claims {n} entries it does not hold",
                self.what
            )));
        }
        Ok(n)
    }
}

/// The child boxes of a container body.
pub(super) type Boxes<'a> = Vec<([u8; 4], &'a [u8])>;

pub(super) fn children(body: &[u8]) -> Result<Boxes<'_>, VisionError> {
    let mut out = Vec::new();
    let mut p = 0usize;
    while p + 8 <= body.len() {
        let size = u32::from_be_bytes([body[p], body[p + 1], body[p + 2], body[p + 3]]) as u64;
        let kind = [body[p + 4], body[p + 5], body[p + 6], body[p + 7]];
        let (size, header) = match size {
            1 => {
                if p + 16 > body.len() {
                    return Err(bad("a box header is cut short"));
                }
                let mut a = [0u8; 8];
                a.copy_from_slice(&body[p + 8..p + 16]);
                (u64::from_be_bytes(a), 16)
            }
            0 => ((body.len() - p) as u64, 8),
            s => (s, 8),
        };
        if size < header as u64 || p as u64 + size > body.len() as u64 {
            return Err(VisionError::Malformed(format!(
                "box '{}' is larger than the box that holds it",
                fourcc(&kind)
            )));
        }
        out.push((kind, &body[p + header..p + size as usize]));
        p += size as usize;
    }
    Ok(out)
}

pub(super) fn child<'a>(body: &'a [u8], kind: &[u8; 4]) -> Result<Option<&'a [u8]>, VisionError> {
    Ok(children(body)?
        .into_iter()
        .find(|(k, _)| k == kind)
        .map(|(_, b)| b))
}

pub(super) fn need<'a>(
    body: &'a [u8],
    kind: &[u8; 4],
    within: &str,
) -> Result<&'a [u8], VisionError> {
    child(body, kind)?
        .ok_or_else(|| VisionError::Malformed(format!("'{within}' has no '{}' box", fourcc(kind))))
}
