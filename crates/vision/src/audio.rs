//! The clip's voice: its AAC track decoded (symphonia) to mono, the edit list applied (the
//! encoder's priming samples dropped), so sample 0 is the sound of frame 0.

use crate::mp4::{read_sample, Codec, Movie};
use crate::VisionError;
use movie::Voice;
use std::io::{Read, Seek};
use symphonia_codec_aac::AacDecoder;
use symphonia_core::codecs::audio::well_known::CODEC_ID_AAC;
use symphonia_core::codecs::audio::{AudioCodecParameters, AudioDecoder, AudioDecoderOptions};
use symphonia_core::packet::PacketRef;
use symphonia_core::units::{Duration, Timestamp};

/// Decode the first audio track; `None` when the clip is silent (no audio track).
pub fn read_voice<R: Read + Seek>(r: &mut R, movie: &Movie) -> Result<Option<Voice>, VisionError> {
    let Some(track) = movie.audio() else {
        return Ok(None);
    };
    let asc = match &track.codec {
        Codec::Aac(asc) => asc.clone(),
        Codec::Other(name) => {
            return Err(VisionError::Codec(format!(
                "{name} audio (only AAC is read)"
            )))
        }
        Codec::H264(_) => return Ok(None),
    };
    let (rate, _) = track.audio.unwrap_or((track.timescale, 1));
    let mut params = AudioCodecParameters::new();
    params.for_codec(CODEC_ID_AAC).with_sample_rate(rate);
    if asc.len() >= 2 {
        params.with_extra_data(asc.into_boxed_slice());
    }
    let mut dec = AacDecoder::try_new(&params, &AudioDecoderOptions::default())
        .map_err(|e| VisionError::Unsupported(format!("this AAC voice: {e}")))?;
    let mut mono: Vec<f32> = Vec::new();
    let mut buf = Vec::new();
    let mut inter: Vec<f32> = Vec::new();
    let mut out_rate = rate;
    for s in &track.samples {
        read_sample(r, s, &mut buf)?;
        let pkt = PacketRef::new(0, Timestamp::new(s.dts), Duration::new(1024), &buf);
        // A damaged packet is silence of its length, not the end of the voice.
        match dec.decode_ref(&pkt) {
            Ok(b) => {
                out_rate = b.spec().rate();
                let ch = b.spec().channels().count().max(1);
                inter.clear();
                b.copy_to_vec_interleaved(&mut inter);
                mono.extend(inter.chunks(ch).map(|c| c.iter().sum::<f32>() / ch as f32));
            }
            Err(_) => mono.extend(std::iter::repeat_n(0.0, 1024)),
        }
    }
    // The edit window is in the track's timescale; samples are at the decoder's rate.
    let to_samples = |ticks: i64| {
        (ticks.max(0) as f64 * out_rate as f64 / track.timescale as f64).round() as usize
    };
    let start = to_samples(track.window.0).min(mono.len());
    let end = track
        .window
        .1
        .map_or(mono.len(), |e| to_samples(e).min(mono.len()));
    let samples = mono[start..end.max(start)].to_vec();
    Ok(Some(Voice {
        samples,
        rate: out_rate,
    }))
}
