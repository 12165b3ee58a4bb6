//! Kitty images: how their pixels travel (shared memory where the terminal can read this
//! machine's, deflated where it answered for that, else plain base64), and each image's
//! transmission taken out of the frame so that it is written before the frame's
//! synchronized update. kitty holds at most 1 MiB of a synchronized update (0.32's
//! parser) and a preview's pixels are 2–3 MB of base64: inside the update they ended it
//! early (frames drawn half old, half new, and a logged error a frame).

use ratatui::buffer::Buffer;
use ratatui::layout::{Rect, Size};
use ratatui::widgets::Widget;
use ratatui_image::errors::Errors;
use ratatui_image::picker::cap_parser::Response;
use ratatui_image::protocol::kitty::Kitty;
use ratatui_image::protocol::Protocol;
use ratatui_image::Image;

/// How a kitty image's pixels reach the terminal.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Transfer {
    /// Base64 in the escape (a forced `--graphics kitty`, or a terminal that answered for
    /// neither of the others).
    #[default]
    Direct,
    /// Deflated, then base64 (`o=z`): a terminal that cannot read this machine's shared
    /// memory is on another one, where the link is what costs.
    Compressed,
    /// A shared-memory object the terminal reads and unlinks (`t=s`): a few bytes on the
    /// terminal's input whatever the image's size.
    SharedMemory,
}

impl Transfer {
    /// The best transfer the terminal answered for.
    pub fn from_answers(responses: &[Response]) -> Transfer {
        let has = |want: &Response| responses.iter().any(|r| r == want);
        if has(&Response::KittySharedMemory) {
            Transfer::SharedMemory
        } else if has(&Response::KittyCompression) {
            Transfer::Compressed
        } else {
            Transfer::Direct
        }
    }
}

/// Makes kitty images under two ids taken in turn: the image on screen keeps its id
/// while the next one is sent, and the terminal never holds more than those two (a new
/// image under an id replaces the old one).
#[derive(Debug)]
pub struct KittyImages {
    ids: [u32; 2],
    next: usize,
    transfer: Transfer,
    is_tmux: bool,
    /// The shared-memory objects of the last images sent: the terminal removes those it
    /// reads; those it never read (its window closed mid-stream) are removed on drop.
    objects: std::collections::VecDeque<String>,
}

/// Objects kept track of: more than can be in flight to a terminal that still reads.
const OBJECTS_KEPT: usize = 8;

impl Drop for KittyImages {
    fn drop(&mut self) {
        for name in &self.objects {
            remove_object(name);
        }
    }
}

impl KittyImages {
    pub fn new(transfer: Transfer, is_tmux: bool) -> KittyImages {
        // Ids of this process's own (another program's images in the same window keep
        // theirs); the top byte is the placeholders' third diacritic, kept small.
        let base = 0x0054_0000 | ((std::process::id() & 0x7fff) << 1);
        KittyImages {
            ids: [base, base + 1],
            next: 0,
            transfer,
            is_tmux,
            objects: Default::default(),
        }
    }

    /// `image` as a kitty image `size` cells large: the protocol (which draws only the
    /// placeholders) and the transmission to write before the frame that shows it.
    pub fn encode(
        &mut self,
        image: image::DynamicImage,
        size: Size,
    ) -> Result<(Protocol, String), Errors> {
        let id = self.ids[self.next];
        self.next = 1 - self.next;
        let protocol = Protocol::Kitty(Kitty::new(
            image,
            size,
            id,
            self.is_tmux,
            self.transfer == Transfer::Compressed,
            self.transfer == Transfer::SharedMemory,
        )?);
        // The protocol puts its transmission in front of the first cell's placeholder the
        // first time it is drawn, and never again: drawn once here, the frame's drawing
        // gives only placeholders.
        let area = Rect::new(0, 0, size.width.max(1), size.height.max(1));
        let mut scratch = Buffer::empty(area);
        Image::new(&protocol).render(area, &mut scratch);
        let first = scratch.content.first().map_or("", |c| c.symbol());
        let transmit = first
            .find(PLACEHOLDER)
            .map_or(first, |end| &first[..end])
            .to_string();
        if let Some(name) = shared_object(&transmit) {
            if self.objects.len() == OBJECTS_KEPT {
                self.objects.pop_front();
            }
            self.objects.push_back(name);
        }
        Ok((protocol, transmit))
    }
}

/// The shared-memory object a transmission names (`t=s`: its payload is the name in
/// base64).
fn shared_object(transmit: &str) -> Option<String> {
    let head = transmit.strip_prefix("\x1b_G")?;
    let (keys, rest) = head.split_once(';')?;
    if !keys.split(',').any(|k| k == "t=s") {
        return None;
    }
    let payload = &rest[..rest.find('\x1b')?];
    use base64::engine::{general_purpose, DecodePaddingMode, Engine, GeneralPurpose};
    // Padded or not: kitty reads both.
    let engine = GeneralPurpose::new(
        &base64::alphabet::STANDARD,
        general_purpose::PAD.with_decode_padding_mode(DecodePaddingMode::Indifferent),
    );
    String::from_utf8(engine.decode(payload).ok()?).ok()
}

/// The character kitty reserves for image placeholders.
const PLACEHOLDER: char = '\u{10EEEE}';

/// A fresh name for the shared-memory probe of the terminal query; [`remove_object`]
/// removes it (or an image's object) where the terminal has not already.
#[cfg(unix)]
pub fn probe_name() -> Option<String> {
    ratatui_image::picker::cap_parser::QueryStdioOptions::probe_kitty_smo()
}

#[cfg(not(unix))]
pub fn probe_name() -> Option<String> {
    None
}

#[cfg(unix)]
pub fn remove_object(name: &str) {
    if let Ok(c) = std::ffi::CString::new(name) {
        // SAFETY: a NUL-terminated name that lives through the call; a name already gone
        // only makes the call fail.
        unsafe { libc::shm_unlink(c.as_ptr()) };
    }
}

#[cfg(not(unix))]
pub fn remove_object(_name: &str) {}

#[cfg(test)]
mod tests {
    use super::*;

    fn picture() -> image::DynamicImage {
        let mut img = image::RgbImage::new(40, 60);
        for (x, y, p) in img.enumerate_pixels_mut() {
            *p = image::Rgb([(x * 6) as u8, (y * 4) as u8, 90]);
        }
        image::DynamicImage::ImageRgb8(img)
    }

    #[test]
    fn the_transfer_follows_the_answers() {
        use Response::*;
        assert_eq!(Transfer::from_answers(&[Kitty, Status]), Transfer::Direct);
        assert_eq!(
            Transfer::from_answers(&[Kitty, KittyCompression, Status]),
            Transfer::Compressed
        );
        assert_eq!(
            Transfer::from_answers(&[Kitty, KittyCompression, KittySharedMemory]),
            Transfer::SharedMemory
        );
    }

    /// The frame holds only placeholders; the transmission, apart, names the image's id,
    /// and two ids are taken in turn.
    #[test]
    fn the_transmission_is_taken_out_of_the_frame() {
        let mut images = KittyImages::new(Transfer::Direct, false);
        let size = Size::new(4, 3);
        let mut ids = Vec::new();
        for _ in 0..3 {
            let (protocol, transmit) = images.encode(picture(), size).unwrap();
            assert!(transmit.starts_with("\x1b_Gq=2,i="), "{transmit:.40?}");
            assert!(transmit.contains("a=T,U=1,f=32,t=d,s=40,v=60,c=4,r=3"));
            assert!(transmit.ends_with("\x1b\\") && !transmit.contains(PLACEHOLDER));
            let id: u32 = transmit["\x1b_Gq=2,i=".len()..]
                .split(',')
                .next()
                .unwrap()
                .parse()
                .unwrap();
            ids.push(id);
            let area = Rect::new(0, 0, 4, 3);
            let mut buf = Buffer::empty(area);
            Image::new(&protocol).render(area, &mut buf);
            for cell in &buf.content {
                assert!(
                    cell.symbol().starts_with(PLACEHOLDER),
                    "{:?}",
                    cell.symbol()
                );
                assert!(!cell.symbol().contains('\x1b'));
            }
        }
        assert_ne!(ids[0], ids[1]);
        assert_eq!(ids[0], ids[2]);
    }

    /// Objects the terminal never read are removed when the images go; the names are
    /// read back from the transmissions.
    #[cfg(target_os = "linux")]
    #[test]
    fn unread_shared_memory_is_removed_on_drop() {
        for payload in ["L3J0dWktYQ==", "L3J0dWktYQ"] {
            let transmit = format!("\x1b_Gq=2,t=s;{payload}\x1b\\");
            assert_eq!(shared_object(&transmit).as_deref(), Some("/rtui-a"));
        }
        let mut images = KittyImages::new(Transfer::SharedMemory, false);
        let mut paths = Vec::new();
        for _ in 0..OBJECTS_KEPT + 2 {
            let (_, transmit) = images.encode(picture(), Size::new(4, 3)).unwrap();
            assert!(transmit.contains(",t=s,"), "{transmit}");
            let name = shared_object(&transmit).expect("the object's name");
            let path = std::path::Path::new("/dev/shm").join(&name[1..]);
            assert!(path.exists(), "{path:?}");
            paths.push(path);
        }
        // The oldest are no longer kept track of: a terminal reads them long before.
        for p in &paths[..2] {
            std::fs::remove_file(p).unwrap();
        }
        drop(images);
        for p in &paths {
            assert!(!p.exists(), "{p:?} left");
        }
        let (_, direct) = KittyImages::new(Transfer::Direct, false)
            .encode(picture(), Size::new(4, 3))
            .unwrap();
        assert_eq!(shared_object(&direct), None);
    }

    #[test]
    fn compressed_images_say_so_and_are_smaller() {
        let size = Size::new(4, 3);
        let (_, plain) = KittyImages::new(Transfer::Direct, false)
            .encode(picture(), size)
            .unwrap();
        let (_, deflated) = KittyImages::new(Transfer::Compressed, false)
            .encode(picture(), size)
            .unwrap();
        assert!(deflated.contains("o=z,") && !plain.contains("o=z"));
        assert!(
            deflated.len() * 2 < plain.len(),
            "{} {}",
            deflated.len(),
            plain.len()
        );
    }
}
