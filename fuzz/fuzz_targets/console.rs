//! The console's page messages: any text a page could send, line by line,
//! interleaved with glove frames of any values and ticks of any length.
//! Whatever is refused, every command stays inside its output's limits and
//! every pulse inside its servo's range.
#![no_main]

use libfuzzer_sys::fuzz_target;
use phalanx_console::{Console, Request, Settings};
use phalanx_glove::presets;
use phalanx_io::wire::Delimited;
use phalanx_io::{GloveFormat, LivePipeline};

fuzz_target!(|data: &[u8]| {
    let format = GloveFormat::delimited(
        Delimited::COMMA,
        &["thumb", "index", "middle", "ring", "little"],
    )
    .unwrap();
    let pipeline = LivePipeline::new(format, presets::inmoov::mapping()).unwrap();
    let Ok(console) = Console::new(pipeline, Vec::new(), Settings::default()) else {
        return;
    };
    let mut console = console
        .with_knowledge_base(phalanx_grasp::presets::inmoov::knowledge_base())
        .unwrap();
    // Lines: `{…}` a request, `f…` eight bytes per value of a frame, else
    // a tick of the line's first byte in milliseconds (or NaN for 255).
    for line in data.split(|&b| b == b'\n').take(200) {
        match line.first() {
            Some(b'{') => {
                if let Ok(text) = std::str::from_utf8(line)
                    && let Ok(request) = Request::parse(text)
                {
                    let _ = console.handle(&request);
                }
            }
            Some(b'f') => {
                let mut values = [f64::NAN; 5];
                for (v, bytes) in values.iter_mut().zip(line[1..].chunks_exact(8)) {
                    *v = f64::from_le_bytes(bytes.try_into().unwrap());
                }
                console.glove_frame(&values).unwrap();
            }
            Some(&ms) => {
                let dt = if ms == 255 { f64::NAN } else { f64::from(ms) * 1e-3 };
                console.tick(dt);
            }
            None => {}
        }
        let mapping = console.pipeline().mapping();
        for (c, o) in console.commands().iter().zip(mapping.outputs()) {
            let (lo, hi) = o.limits().electrical();
            let v = c.value_in(o.unit());
            assert!(v >= lo && v <= hi, "{}: {v} outside [{lo}, {hi}]", o.name());
        }
        let limits = console.pipeline().pulse_limits_us();
        for (p, (lo, hi)) in console.pulses_us().iter().zip(limits) {
            assert!(
                *p >= f64::from(*lo) - 0.5 && *p <= f64::from(*hi) + 0.5,
                "pulse {p} outside [{lo}, {hi}]"
            );
        }
    }
});
