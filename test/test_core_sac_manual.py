"""``sac_update: manual`` / ``compiled``: the fast update paths (core/sac_fast.py, with the
hand-derived backward of core/sac_manual.py) against the reference autograd update (core/sac.py)."""
from __future__ import annotations

import pytest
import torch

from gargaml_learner.core import ConfigError, load_config
from gargaml_learner.core.normalizer import GoalObsNormalizer
from gargaml_learner.core import sac_fast
from gargaml_learner.core.config import SAC_UPDATES
from gargaml_learner.core.sac import SAC, SAC_UPDATE_PATHS, reference_update

torch.set_num_threads(1)
B, OBS, G, A = 128, 7, 3, 4


def make_sac(update, precision="float32", hidden=(64, 64), learn_alpha=True, clip_return=-50.0, alpha_lr=1e-3):
    torch.manual_seed(0)  # the same initial networks for every update path
    return SAC(obs_dim=OBS, goal_dim=G, action_dim=A, normalizer=GoalObsNormalizer(OBS, G), hidden_sizes=hidden,
               init_alpha=0.3, learn_alpha=learn_alpha, clip_return=clip_return, tau=0.05, update=update,
               precision=precision, alpha_lr=alpha_lr)


def batches(n, seed=1, n_step_discount=True):
    g = torch.Generator().manual_seed(seed)
    out = []
    for _ in range(n):
        b = {"obs": torch.randn(B, OBS, generator=g), "next_obs": torch.randn(B, OBS, generator=g),
             "goal": torch.randn(B, G, generator=g), "action": torch.rand(B, A, generator=g) * 2 - 1,
             "reward": -(torch.rand(B, generator=g) < 0.7).float()}
        if n_step_discount:  # n-step returns: a per-sample discount gamma^n'
            b["discount"] = 0.98 ** torch.randint(1, 4, (B,), generator=g).float()
        out.append(b)
    return out


def parameters(sac):
    return [*sac.actor.parameters(), *sac.critic.parameters(), *sac.critic_target.parameters(), sac.log_alpha]


def optimiser_states(sac):
    """Every Adam state tensor (step, exp_avg, exp_avg_sq) of the actor + temperature and the critic optimisers."""
    return [t for opt in (sac.actor_opt, sac.critic_opt)
            for _, state in sorted(opt.state_dict()["state"].items()) for _, t in sorted(state.items())]


def assert_updates_equal(ref, other, data, rtol, atol):
    """Update both SACs on each batch with the same random draws: after every update (the first
    one and each later one) equal statistics, parameters (actor, critics, targets, temperature)
    and optimiser states."""
    for i, b in enumerate(data):
        torch.manual_seed(7)
        s_ref = ref.update(b)
        torch.manual_seed(7)
        s_other = other.update(b)
        assert s_other.keys() == s_ref.keys()
        for k in s_ref:
            torch.testing.assert_close(s_other[k], s_ref[k], rtol=rtol, atol=atol, msg=f"update {i}: {k}")
        for p_ref, p_other in zip(parameters(ref), parameters(other), strict=True):
            torch.testing.assert_close(p_other, p_ref, rtol=rtol, atol=atol, msg=f"update {i}: parameters")
        states_ref, states_other = optimiser_states(ref), optimiser_states(other)
        assert len(states_ref) == len(states_other) > 0
        for t_ref, t_other in zip(states_ref, states_other):
            torch.testing.assert_close(t_other, t_ref, rtol=rtol, atol=atol, msg=f"update {i}: optimiser state")


@pytest.mark.parametrize("hidden, learn_alpha, clip_return, n_step, alpha_lr", [
    ((64, 64), True, -50.0, True, 1e-3), ((64, 64), False, None, False, 1e-3), ((32,), True, 50.0, False, 1e-3),
    ((16, 16, 16), True, -50.0, True, 3e-3)])
def test_manual_update_equals_autograd_in_float32(hidden, learn_alpha, clip_return, n_step, alpha_lr):
    """Same draws, same maths: after each of 5 updates every parameter (actor, critics, targets,
    temperature), optimiser state and returned statistic equals the reference's to float32
    rounding. Any wrong term of the derived backward (a sign, a missing tanh' or entropy
    factor), or of the reference update, breaks it."""
    if clip_return is not None and clip_return > 0:  # 0/1 rewards for the positive clip
        data = [{**b, "reward": b["reward"] + 1.0} for b in batches(5, n_step_discount=n_step)]
    else:
        data = batches(5, n_step_discount=n_step)
    ref = make_sac("autograd", hidden=hidden, learn_alpha=learn_alpha, clip_return=clip_return, alpha_lr=alpha_lr)
    man = make_sac("manual", hidden=hidden, learn_alpha=learn_alpha, clip_return=clip_return, alpha_lr=alpha_lr)
    assert_updates_equal(ref, man, data, rtol=1e-5, atol=1e-6)
    assert not any(torch.equal(a, b) for a, b in zip(ref.actor.parameters(), make_sac("autograd").actor.parameters()))


def test_each_update_path_is_picked_once_from_one_table():
    """SAC_UPDATE_PATHS holds one function per sac_update value; a SAC takes its path from it at
    construction, and SAC.update calls that."""
    assert SAC_UPDATE_PATHS == {"autograd": reference_update, "manual": sac_fast.manual_update,
                                "compiled": sac_fast.compiled_update}
    assert tuple(SAC_UPDATE_PATHS) == SAC_UPDATES
    for name, fn in SAC_UPDATE_PATHS.items():
        assert make_sac(name).update_step is fn


def test_the_reference_update_does_not_read_the_update_path():
    """reference_update on a SAC built for the manual path runs the reference, bit for bit."""
    ref, man = make_sac("autograd"), make_sac("manual")
    for b in batches(2):
        torch.manual_seed(7)
        s_ref = ref.update(b)
        torch.manual_seed(7)
        s_man = reference_update(man, b)
        assert all(torch.equal(s_man[k], s_ref[k]) for k in s_ref)
    assert all(torch.equal(a, b) for a, b in zip(parameters(man), parameters(ref), strict=True))
    assert all(torch.equal(a, b) for a, b in zip(optimiser_states(man), optimiser_states(ref), strict=True))


def cosine(a, b):
    return float(torch.nn.functional.cosine_similarity(a.flatten(), b.flatten(), dim=0))


def test_manual_bfloat16_gradients_agree_with_float32():
    assert_bfloat16_update_agrees_with_float32("manual")


def assert_bfloat16_update_agrees_with_float32(update):
    """bf16 matmuls, float32 losses: every parameter's gradient points the way float32's does."""
    ref, man = make_sac("autograd", hidden=(256, 256)), make_sac(update, "bfloat16", hidden=(256, 256))
    b = batches(1)[0]
    torch.manual_seed(7)
    s_ref = ref.update(b)
    torch.manual_seed(7)
    s_man = man.update(b)
    torch.testing.assert_close(s_man["td_target"], s_ref["td_target"], rtol=0.02, atol=0.02)
    torch.testing.assert_close(s_man["critic_loss"], s_ref["critic_loss"], rtol=0.03, atol=0.01)
    torch.testing.assert_close(s_man["actor_loss"], s_ref["actor_loss"], rtol=0.03, atol=0.01)
    for (name, p_ref), p_man in zip([*ref.actor.named_parameters(), *ref.critic.named_parameters()],
                                    [*man.actor.parameters(), *man.critic.parameters()]):
        assert p_man.grad.dtype == torch.float32
        assert cosine(p_man.grad, p_ref.grad) > 0.99, name
    assert cosine(man.log_alpha.grad, ref.log_alpha.grad) > 0.99


def test_manual_bfloat16_training_follows_float32():
    """200 updates on a fixed batch: the bf16 manual critic fits as well as float32 autograd's."""
    ref, man = make_sac("autograd"), make_sac("manual", "bfloat16")
    b = batches(1)[0]
    torch.manual_seed(3)
    l_ref = torch.stack([ref.update(b)["critic_loss"] for _ in range(200)])
    torch.manual_seed(3)
    l_man = torch.stack([man.update(b)["critic_loss"] for _ in range(200)])
    assert float(l_man[-20:].mean()) < 0.5 * float(l_man[:20].mean())
    assert abs(float(l_man[-20:].mean()) - float(l_ref[-20:].mean())) <= 0.25 * float(l_ref[-20:].mean()) + 1e-3


def test_squashed_gaussian_log_density_is_the_tanh_transformed_normal():
    """The one sampling formula of actor and hand-derived update: its action and log-density
    are torch.distributions' tanh-transformed Gaussian's, summed over action dims."""
    from torch.distributions import Independent, Normal, TransformedDistribution
    from torch.distributions.transforms import TanhTransform

    from gargaml_learner.core.networks import squashed_gaussian_sample

    g = torch.Generator().manual_seed(3)
    mean, log_std = torch.randn(64, A, generator=g), torch.rand(64, A, generator=g) * 3 - 2.5
    eps = torch.randn(64, A, generator=g)
    action, log_prob, std = squashed_gaussian_sample(mean, log_std, eps)
    dist = TransformedDistribution(Independent(Normal(mean, log_std.exp()), 1), [TanhTransform()])
    torch.testing.assert_close(action, torch.tanh(mean + std * eps))
    inside = action.abs().amax(-1) < 0.999  # TanhTransform's inverse loses precision at +-1
    torch.testing.assert_close(log_prob[inside], dist.log_prob(action)[inside], rtol=1e-4, atol=1e-4)


def test_sac_update_is_a_checked_config_value():
    assert load_config("budget", ["sac_update=manual"]).sac_update == "manual"
    with pytest.raises(ConfigError, match="sac_update"):
        load_config("budget", ["sac_update=fast"])
    with pytest.raises(ValueError, match="update"):
        make_sac("jit")


@pytest.mark.slow
def test_compiled_update_equals_autograd_in_float32():
    """torch.compile of the same two gradient functions (inductor reorders float sums: looser
    tolerance than eager); the compiled bf16 path agrees with float32 as the manual one does."""
    assert_updates_equal(make_sac("autograd"), make_sac("compiled"), batches(3), rtol=1e-4, atol=1e-5)
    assert_bfloat16_update_agrees_with_float32("compiled")
