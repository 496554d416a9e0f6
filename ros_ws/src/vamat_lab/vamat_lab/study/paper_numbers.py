"""The paper's numbers the study's report sets beside vamat's (reference/benchmarks.md).

ObjectFolder objects, ImageNet-pretrained networks, a random split of the samples (the
by-sample protocol, most likely), no intervals given: Table 2 (one sample), Tables 4-6 (majority
voting over 1, 3 and 5 samples, the fusion's Table 6) and Table 3 (per backbone, with the
training time on an NVIDIA T4).
"""

#: Table 2: accuracy (%) of one sample per strategy and modality.
PAPER_TABLE_2 = {
    "attention": {"vision": 81.5, "touch": 74.21, "audio": 98.91},
    "random": {"vision": 66.1, "touch": 66.38, "audio": 94.87},
}
#: Tables 4 and 5: accuracy (%) of majority voting over n samples, (vision, touch, audio) per n.
PAPER_VOTING = {
    "random": {1: (70.27, 66.33, 94.87), 3: (86.49, 71.75, 95.80), 5: (87.84, 76.67, 97.22)},
    "attention": {1: (81.63, 74.21, 98.91), 3: (91.84, 84.65, 99.20), 5: (91.84, 88.33, 100.0)},
}
#: Table 6: accuracy (%) of voting with the feature-fusion MLP per n (listed under attention).
PAPER_FUSION = {1: 98.92, 3: 99.58, 5: 100.0}
#: Table 3: accuracy (%) and training time (s, NVIDIA T4) per backbone, attention / random.
PAPER_TABLE_3 = {
    "resnet18": {
        "vision": ((81.50, 66.10), (1401, 1520)),
        "touch": ((74.21, 66.38), (649, 976)),
        "audio": ((98.91, 94.87), (2587, 2731)),
    },
    "densenet121": {
        "vision": ((92.07, 88.38), (2105, 2578)),
        "touch": ((65.48, 61.04), (1135, 1646)),
        "audio": ((97.61, 88.88), (3206, 3710)),
    },
    "efficientnet_b0": {
        "vision": ((89.01, 76.38), (1565, 1975)),
        "touch": ((71.26, 69.12), (655, 992)),
        "audio": ((94.61, 90.18), (2100, 2501)),
    },
}
