//! The CSV readers: a data set by named columns, and a grasp knowledge
//! base. Whatever loads must write and read back the same, and a base
//! must predict inside its servo limits.
#![no_main]

use libfuzzer_sys::fuzz_target;
use phalanx_fuzz::{case, number};
use phalanx_grasp::{GraspPredictor, KnnGrasp, KnowledgeBase, ObjectFeatures};
use phalanx_learn::Dataset;
use phalanx_math::Persist;

fuzz_target!(|data: &[u8]| {
    let Some((kind, doc, xs)) = case(data) else {
        return;
    };
    if kind % 2 == 0 {
        if let Ok(d) = Dataset::from_reader(doc, &["a", "b"], &["c"]) {
            let mut out = Vec::new();
            d.to_writer(&mut out).unwrap();
            let back = Dataset::from_reader(out.as_slice(), &["a", "b"], &["c"]).unwrap();
            assert_eq!(back, d);
        }
    } else if let Ok(kb) = KnowledgeBase::from_reader(doc) {
        let mut out = Vec::new();
        kb.to_writer(&mut out).unwrap();
        let back = KnowledgeBase::from_reader(out.as_slice()).unwrap();
        assert_eq!(back.records(), kb.records());
        if let Ok(knn) = KnnGrasp::new(&kb, 3) {
            let o = ObjectFeatures {
                diameter_mm: number(&xs, 0),
                height_mm: number(&xs, 1),
                location_in: number(&xs, 2),
            };
            if let Ok(p) = knn.predict(&o) {
                for (f, a) in p.angles.iter() {
                    assert!(kb.servo_limits()[f].contains(*a), "{f:?} at {a:?}");
                }
            }
        }
    }
});
