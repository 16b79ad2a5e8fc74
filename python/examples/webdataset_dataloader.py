"""Feeds a torch DataLoader from the WebDataset shards of `pdhuman export webdataset`.

    python3 examples/webdataset_dataloader.py 'out/wds/train-{000000..000126}.tar' --fields rgb

Each worker reads whole shards (give at least as many shards as workers); only the image fields asked
for are decoded, by pdhuman_reader (WebDataset's own decoders would read the IUV PNG as 8-bit).
"""

import argparse
import functools

import torch
import webdataset as wds

from pdhuman_reader import IMAGE_FIELDS, sample_to_torch, shard_sample


def to_tensors(sample, fields):
    return sample_to_torch(shard_sample(sample, fields))


def shard_loader(urls, fields=IMAGE_FIELDS, batch_size=8, num_workers=0):
    """A DataLoader over the shards ``urls`` (a list or WebDataset's brace pattern) yielding batches of
    the samples :class:`pdhuman_reader.PDHumanDataset` gives, as tensors."""
    pipeline = wds.WebDataset(urls, shardshuffle=False).map(functools.partial(to_tensors, fields=fields))
    return torch.utils.data.DataLoader(pipeline, batch_size=batch_size, num_workers=num_workers)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("urls")
    parser.add_argument("--fields", nargs="*", default=list(IMAGE_FIELDS))
    parser.add_argument("--batch-size", type=int, default=8)
    parser.add_argument("--workers", type=int, default=0)
    args = parser.parse_args()
    for batch in shard_loader(args.urls, args.fields, args.batch_size, args.workers):
        print(batch["id"], {k: tuple(v.shape) for k, v in batch.items() if isinstance(v, torch.Tensor)})


if __name__ == "__main__":
    main()
