"""A few training steps lower the loss (on fixed evaluation batches)."""

from handover.imagery.data_engine import load_dataset
from handover.imagery.train import Trainer, TrainConfig


def test_training_steps_lower_the_loss():
    ds = load_dataset().subset(("hammer", "cup"))
    trainer = Trainer(ds, TrainConfig(object_ids=("hammer", "cup"), steps=40, batch=32, lr=2e-3, seed=1))
    before = trainer.evaluate(batches=2, size=64)
    for _ in range(40):
        trainer.step()
    after = trainer.evaluate(batches=2, size=64)
    assert after["total"] < 0.7 * before["total"], (before, after)
    assert after["vertex"] < before["vertex"] and after["contact_bce"] < before["contact_bce"]
