"""The disagreement ensembles agree where they were trained and disagree on inputs they never saw."""

from __future__ import annotations

import torch

from core.models import ChangeEnsemble, EnsembleConfig, LatentEnsemble, RSSMState, batch_to_tensors
from tests.core.models.synthetic import pushing_batch

STEPS = 150


def _posterior(model, seed: int, frames: torch.Tensor | None = None):
    data = batch_to_tensors(pushing_batch(16, 10, size=model.config.obs_size, seed=seed), model.device)
    if frames is not None:
        data["frames"] = frames
    with torch.no_grad():
        torch.manual_seed(seed)
        posterior = model.observe(data["frames"], data["actions"])
    return posterior, data["actions"]


def _noise_frames(like: torch.Tensor) -> torch.Tensor:
    generator = torch.Generator().manual_seed(11)
    return torch.randint(0, 256, like.shape, dtype=torch.uint8, generator=generator)


def test_change_ensemble_disagrees_more_on_unseen_inputs(trained_world_model):
    model, _ = trained_world_model
    torch.manual_seed(0)
    ensemble = ChangeEnsemble(EnsembleConfig(members=5, hidden_dim=64), model.config)
    posterior, actions = _posterior(model, seed=100)
    with torch.no_grad():
        change = model.change(posterior)
    first = ensemble.update(change, posterior.stoch, actions)
    for _ in range(STEPS):
        last = ensemble.update(change, posterior.stoch, actions)
    assert last["loss/change_ensemble"] < first["loss/change_ensemble"], (first, last)

    generator = torch.Generator().manual_seed(5)
    unseen_change = torch.rand(change[:-1].shape, generator=generator)
    unseen_stoch = RSSMState(posterior.deter, posterior.stoch.flip(-1), posterior.logits).stoch[:-1]
    with torch.no_grad():
        seen = ensemble.disagreement(change[:-1], posterior.stoch[:-1], actions).mean()
        unseen = ensemble.disagreement(unseen_change, unseen_stoch, actions).mean()
        pooled = ensemble.pooled_disagreement(ensemble.pool(change[:-1]), posterior.stoch[:-1], actions).mean()
    torch.testing.assert_close(pooled, seen)
    assert unseen > 3 * seen, (float(seen), float(unseen))


def test_latent_ensemble_disagrees_more_on_unseen_sequences_and_frames(trained_world_model):
    model, _ = trained_world_model
    torch.manual_seed(0)
    ensemble = LatentEnsemble(EnsembleConfig(members=5, hidden_dim=64, learning_rate=3e-3), model.config)
    posterior, actions = _posterior(model, seed=200)
    features = model.features(posterior)
    first = ensemble.update(features, posterior.stoch, actions)
    for _ in range(STEPS):
        last = ensemble.update(features, posterior.stoch, actions)
    assert last["loss/latent_ensemble"] < first["loss/latent_ensemble"], (first, last)

    held_out, held_out_actions = _posterior(model, seed=201)
    noise, noise_actions = _posterior(model, seed=201, frames=_noise_frames(
        batch_to_tensors(pushing_batch(16, 10, size=model.config.obs_size, seed=201), model.device)["frames"]))
    with torch.no_grad():
        seen = ensemble.disagreement(features[:-1], actions).mean()
        unseen = ensemble.disagreement(model.features(noise)[:-1], noise_actions).mean()
        held = ensemble.disagreement(model.features(held_out)[:-1], held_out_actions).mean()
    assert held > 1.3 * seen, (float(seen), float(held), float(unseen))
    assert unseen > 1.3 * seen, (float(seen), float(held), float(unseen))


def test_ensemble_members_differ_and_training_state_round_trips(tmp_path, trained_world_model):
    model, _ = trained_world_model
    torch.manual_seed(0)
    ensemble = ChangeEnsemble(EnsembleConfig(members=3, hidden_dim=32), model.config)
    posterior, actions = _posterior(model, seed=300)
    with torch.no_grad():
        change = model.change(posterior)
    ensemble.update(change, posterior.stoch, actions)
    predictions = ensemble.predict(change[:-1], posterior.stoch[:-1], actions)
    assert predictions.shape == (3, 10, 16, ensemble.config.pooled_size**2), predictions.shape
    assert not torch.allclose(predictions[0], predictions[1])

    torch.save(ensemble.training_state(), tmp_path / "ensemble.pt")
    torch.manual_seed(1)
    restored = ChangeEnsemble(EnsembleConfig(members=3, hidden_dim=32), model.config)
    restored.load_training_state(torch.load(tmp_path / "ensemble.pt"))
    after = ensemble.update(change, posterior.stoch, actions)
    restored_after = restored.update(change, posterior.stoch, actions)
    assert after == restored_after
