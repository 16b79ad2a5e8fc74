"""The dataset directory as a sequence of samples (layout: docs/FORMAT.md of pdhuman)."""

import json
import os

from .annotations import annotations
from .decode import read_bytes
from .fields import IMAGE_FIELDS, add_image, check_fields, decode_field, sample_arrays

SPLITS = ("train", "test")


class PDHumanDataset:
    """Samples of one split, optionally restricted to a protocol (the ids in protocols/{split}_p{k}.txt).

    ``dataset[i]`` returns a dict of numpy arrays: the annotations, and the image fields named in
    ``fields`` (of IMAGE_FIELDS; only those files are read), each checked to be of the record's
    image_size; a sample's image arrays are views of one allocation (see :func:`sample_arrays`).
    ``dataset.records`` holds the raw JSON records, parsed once here.
    """

    def __init__(self, root, split="train", protocol=None, fields=IMAGE_FIELDS):
        self.fields = check_fields(fields)
        self.root = os.fspath(root)
        manifest_path = os.path.join(self.root, "dataset.json")
        if not os.path.isfile(manifest_path):
            raise FileNotFoundError(f"{self.root} holds no pdhuman dataset (no dataset.json)")
        with open(manifest_path) as f:
            self.manifest = json.load(f)
        available = [s for s in SPLITS if s in self.manifest.get("splits", {})]
        if split not in available:
            raise ValueError(f"{self.root}: split {split!r} is not in this dataset (it has {available})")
        self.split = split
        self.protocol = protocol
        with open(os.path.join(self.root, "samples", f"{split}.jsonl")) as f:
            records = [json.loads(line) for line in f if line.strip()]
        if protocol is not None:
            thresholds = self.manifest["recipe"]["splits"][split].get("protocols", [])
            if not isinstance(protocol, int) or not 1 <= protocol <= len(thresholds):
                raise ValueError(f"{self.root}: split {split!r} has protocols 1..{len(thresholds)} (thresholds {thresholds}), not {protocol!r}")
            with open(os.path.join(self.root, "protocols", f"{split}_p{protocol}.txt")) as f:
                members = {line.strip() for line in f if line.strip()}
            records = [r for r in records if r["id"] in members]
        self.records = records

    def __len__(self):
        return len(self.records)

    def __getitem__(self, i):
        record = self.records[i]
        sample = annotations(record)
        files = record["files"]  # None in a records-only dataset
        # The sample's arrays, views of one allocation (see sample_arrays), sized by the record.
        out = sample_arrays(record["image_size"], self.fields) if files is not None and self.fields else None
        for field in self.fields:
            image = None
            if files is not None:
                if field not in files:
                    raise ValueError(
                        f"{self.root}: sample {self.split}/{record['id']} records no {field!r} file "
                        f"(it has {sorted(files)}: a dataset written before that file existed); leave {field!r} out of fields="
                    )
                path = os.path.join(self.root, files[field]["path"])
                image = decode_field(field, read_bytes(path), path, out)
            add_image(sample, field, image, out)
        return sample
