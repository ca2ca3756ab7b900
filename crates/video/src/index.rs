//! A defensive rebuild of the MP4 index (`moov`) before the `mp4` crate parses it.
//!
//! The parser trusts box sizes: a child box whose size is too small makes it read
//! past the box and seek back, which on damaged files can loop forever. Here the
//! box tree is walked with every size checked against its parent, and a minimal
//! `moov` is rebuilt that keeps only what decoding needs (`mvhd`; per H.264 video
//! track `tkhd`, `edts/elst`, `mdhd`, `hdlr`, `vmhd`, a canonical `dinf`, and the
//! sample tables with the first `avc1` entry and its `avcC`). Damage then gives an
//! error naming the box and byte, never a hang or a panic.

/// A box found inside a parent: its type and its payload (after the header).
struct RawBox<'a> {
    name: [u8; 4],
    body: &'a [u8],
    /// Offset of the box in the buffer given to [`children`].
    at: usize,
}

fn name_str(n: &[u8; 4]) -> String {
    n.iter()
        .map(|&b| if b.is_ascii_graphic() { b as char } else { '?' })
        .collect()
}

/// Splits `buf` into the boxes that must exactly tile it. `base` is the byte
/// offset of `buf` in the file, for messages.
fn children<'a>(buf: &'a [u8], base: u64, parent: &str) -> Result<Vec<RawBox<'a>>, String> {
    let mut out = Vec::new();
    let mut off = 0usize;
    while off < buf.len() {
        let at = base + off as u64;
        if buf.len() - off < 8 {
            return Err(format!(
                "{} stray bytes at the end of '{parent}' (byte {at})",
                buf.len() - off
            ));
        }
        let size32 = u32::from_be_bytes([buf[off], buf[off + 1], buf[off + 2], buf[off + 3]]);
        let name = [buf[off + 4], buf[off + 5], buf[off + 6], buf[off + 7]];
        let (size, hdr) = if size32 == 1 {
            if buf.len() - off < 16 {
                return Err(format!(
                    "box '{}' at byte {at} is cut short",
                    name_str(&name)
                ));
            }
            let mut b = [0u8; 8];
            b.copy_from_slice(&buf[off + 8..off + 16]);
            (u64::from_be_bytes(b), 16usize)
        } else {
            (u64::from(size32), 8usize)
        };
        if size < hdr as u64 || size > (buf.len() - off) as u64 {
            return Err(format!(
                "box '{}' at byte {at} has size {size}, which does not fit in '{parent}' ({} bytes left)",
                name_str(&name),
                buf.len() - off
            ));
        }
        let size = size as usize;
        out.push(RawBox {
            name,
            body: &buf[off + hdr..off + size],
            at: off,
        });
        off += size;
    }
    Ok(out)
}

fn make_box(name: &[u8; 4], parts: &[&[u8]]) -> Result<Vec<u8>, String> {
    let len: usize = 8 + parts.iter().map(|p| p.len()).sum::<usize>();
    let size =
        u32::try_from(len).map_err(|_| format!("box '{}' larger than 4 GiB", name_str(name)))?;
    let mut v = Vec::with_capacity(len);
    v.extend_from_slice(&size.to_be_bytes());
    v.extend_from_slice(name);
    for p in parts {
        v.extend_from_slice(p);
    }
    Ok(v)
}

fn raw(b: &RawBox<'_>) -> Result<Vec<u8>, String> {
    make_box(&b.name, &[b.body])
}

/// What the rebuild found: the new `moov` box and a description of every track.
pub(crate) struct Rebuilt {
    pub moov: Vec<u8>,
    pub tracks: Vec<String>,
}

/// Rebuilds the `moov` box whose payload is `body`, found at byte `at` of the file.
pub(crate) fn rebuild_moov(body: &[u8], at: u64) -> Result<Rebuilt, String> {
    let base = at + 8;
    let kids = children(body, base, "moov")?;
    let mut parts: Vec<Vec<u8>> = Vec::new();
    let mut tracks = Vec::new();
    let mut have_mvhd = false;
    for k in &kids {
        match &k.name {
            b"mvhd" if !have_mvhd => {
                have_mvhd = true;
                parts.insert(0, raw(k)?);
            }
            b"trak" => {
                let (kind, rebuilt) = rebuild_trak(k.body, base + k.at as u64 + 8)?;
                tracks.push(format!("track {}: {kind}", tracks.len() + 1));
                if let Some(t) = rebuilt {
                    parts.push(t);
                }
            }
            _ => {}
        }
    }
    if !have_mvhd {
        return Err("the index has no movie header (mvhd)".into());
    }
    let refs: Vec<&[u8]> = parts.iter().map(|p| p.as_slice()).collect();
    Ok(Rebuilt {
        moov: make_box(b"moov", &refs)?,
        tracks,
    })
}

fn find<'a, 'b>(kids: &'b [RawBox<'a>], name: &[u8; 4]) -> Option<&'b RawBox<'a>> {
    kids.iter().find(|k| &k.name == name)
}

fn need<'a, 'b>(
    kids: &'b [RawBox<'a>],
    name: &[u8; 4],
    parent: &str,
) -> Result<&'b RawBox<'a>, String> {
    find(kids, name).ok_or_else(|| format!("'{parent}' has no '{}' box", name_str(name)))
}

/// Returns the sample-entry kind of the track and, for H.264 video, the rebuilt `trak`.
fn rebuild_trak(body: &[u8], base: u64) -> Result<(String, Option<Vec<u8>>), String> {
    let kids = children(body, base, "trak")?;
    let tkhd = need(&kids, b"tkhd", "trak")?;
    let mdia = need(&kids, b"mdia", "trak")?;
    let mdia_base = base + mdia.at as u64 + 8;
    let mk = children(mdia.body, mdia_base, "mdia")?;
    let mdhd = need(&mk, b"mdhd", "mdia")?;
    let hdlr = need(&mk, b"hdlr", "mdia")?;
    let minf = need(&mk, b"minf", "mdia")?;
    let minf_base = mdia_base + minf.at as u64 + 8;
    let nk = children(minf.body, minf_base, "minf")?;
    let stbl = need(&nk, b"stbl", "minf")?;
    let stbl_base = minf_base + stbl.at as u64 + 8;
    let sk = children(stbl.body, stbl_base, "stbl")?;
    let stsd = need(&sk, b"stsd", "stbl")?;
    if stsd.body.len() < 8 {
        return Err(format!(
            "'stsd' at byte {} is too short",
            stbl_base + stsd.at as u64
        ));
    }
    let stsd_base = stbl_base + stsd.at as u64 + 16;
    let entries = children(&stsd.body[8..], stsd_base, "stsd")?;
    let Some(first) = entries.first() else {
        return Ok(("no sample description".into(), None));
    };
    let kind = name_str(&first.name);
    let Some(avc1) = entries
        .iter()
        .find(|e| &e.name == b"avc1" || &e.name == b"avc3")
    else {
        return Ok((kind, None));
    };
    if &avc1.name == b"avc3" {
        return Ok(("avc3 (in-band parameter sets, not supported)".into(), None));
    }
    // VisualSampleEntry: 78 bytes of fixed fields, then boxes (avcC, pasp, btrt, ...).
    if avc1.body.len() < 78 {
        return Err("'avc1' sample entry is too short".into());
    }
    let avc1_base = stsd_base + avc1.at as u64 + 8;
    let ak = children(&avc1.body[78..], avc1_base + 78, "avc1")?;
    let avcc = need(&ak, b"avcC", "avc1")?;
    let new_avc1 = make_box(b"avc1", &[&avc1.body[..78], &raw(avcc)?])?;
    let mut stsd_body = Vec::new();
    stsd_body.extend_from_slice(&stsd.body[..4]);
    stsd_body.extend_from_slice(&1u32.to_be_bytes());
    stsd_body.extend_from_slice(&new_avc1);
    let mut stbl_parts = vec![make_box(b"stsd", &[&stsd_body])?];
    for name in [
        b"stts", b"ctts", b"stss", b"stsc", b"stsz", b"stco", b"co64",
    ] {
        if let Some(b) = find(&sk, name) {
            stbl_parts.push(raw(b)?);
        }
    }
    let stbl_refs: Vec<&[u8]> = stbl_parts.iter().map(|p| p.as_slice()).collect();
    let new_stbl = make_box(b"stbl", &stbl_refs)?;
    // A canonical data-information box: one self-contained 'url ' entry.
    let url = make_box(b"url ", &[&[0, 0, 0, 1]])?;
    let dref = make_box(b"dref", &[&[0, 0, 0, 0], &1u32.to_be_bytes(), &url])?;
    let dinf = make_box(b"dinf", &[&dref])?;
    let mut minf_parts = Vec::new();
    if let Some(v) = find(&nk, b"vmhd") {
        minf_parts.push(raw(v)?);
    }
    minf_parts.push(dinf);
    minf_parts.push(new_stbl);
    let minf_refs: Vec<&[u8]> = minf_parts.iter().map(|p| p.as_slice()).collect();
    let new_minf = make_box(b"minf", &minf_refs)?;
    let new_mdia = make_box(b"mdia", &[&raw(mdhd)?, &raw(hdlr)?, &new_minf])?;
    let mut trak_parts = vec![raw(tkhd)?];
    if let Some(edts) = find(&kids, b"edts") {
        let ek = children(edts.body, base + edts.at as u64 + 8, "edts")?;
        if let Some(elst) = find(&ek, b"elst") {
            trak_parts.push(make_box(b"edts", &[&raw(elst)?])?);
        }
    }
    trak_parts.push(new_mdia);
    let trak_refs: Vec<&[u8]> = trak_parts.iter().map(|p| p.as_slice()).collect();
    Ok((kind, Some(make_box(b"trak", &trak_refs)?)))
}
