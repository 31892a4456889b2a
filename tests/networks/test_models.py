"""Networks, normaliser, Gaussian policy, specs and input injection, against hand-computed values."""

import dataclasses
import json
import math

import numpy as np
import pytest
import torch

from plaid.config import ConfigError, from_dict
from plaid.networks import (
    BlindNet,
    GaussianPolicy,
    NetConfig,
    RunningNorm,
    SightedNet,
    ValueFunction,
    build_policy,
    build_value,
    from_spec,
    inject_terrain,
    num_parameters,
)

LOG_2PI = math.log(2.0 * math.pi)


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _obs(n, seed=0, terrain_scale=0.3):
    g = torch.Generator().manual_seed(seed)
    x = torch.randn(n, 104, generator=g)
    x[:, 54:] *= terrain_scale
    return x


# --------------------------------------------------------------------------- RunningNorm

def test_running_norm_matches_numpy_over_all_batches():
    rng = np.random.default_rng(1)
    batches = [rng.normal(loc=[1000.0, -3.0, 0.0], scale=[5.0, 0.01, 2.0], size=(n, 3))
               .astype(np.float32) for n in (7, 100, 1, 33)]
    norm = RunningNorm(3)
    for b in batches:
        norm.update(torch.from_numpy(b))
    data = np.concatenate(batches).astype(np.float64)
    np.testing.assert_allclose(norm.mean.numpy(), data.mean(0), rtol=0, atol=1e-5)
    np.testing.assert_allclose(norm.var.numpy(), data.var(0, ddof=0), rtol=0, atol=1e-5)
    np.testing.assert_array_equal(norm.count.numpy(), [141, 141, 141])


def test_running_norm_hand_computed_and_split_invariant():
    norm = RunningNorm(2)
    norm.update(torch.tensor([[1.0, 2.0], [3.0, 2.0]]))
    np.testing.assert_allclose(norm.mean.numpy(), [2.0, 2.0])
    np.testing.assert_allclose(norm.var.numpy(), [1.0, 0.0])
    norm.update(torch.tensor([[5.0, 2.0]]))  # column 0 is 1, 3, 5
    np.testing.assert_allclose(norm.mean.numpy(), [3.0, 2.0])
    np.testing.assert_allclose(norm.var.numpy(), [8.0 / 3.0, 0.0])

    x = torch.randn(60, 4, dtype=torch.float64) * 3 + 7
    one, many = RunningNorm(4), RunningNorm(4)
    one.update(x)
    for chunk in torch.split(x, [1, 20, 2, 37]):
        many.update(chunk)
    for name in ("mean", "var", "count"):
        torch.testing.assert_close(getattr(many, name), getattr(one, name), rtol=0, atol=1e-12)


def test_running_norm_starts_as_identity_and_standardises():
    norm = RunningNorm(2)
    x = torch.tensor([[0.5, -2.0]])
    torch.testing.assert_close(norm(x), x, rtol=0, atol=1e-7)  # mean 0, var 1 before any data
    norm.update(torch.tensor([[-1.0, 10.0], [1.0, 14.0]]))  # mean (0, 12), var (1, 4)
    out = norm(torch.tensor([[2.0, 13.0], [0.0, 8.0]]))
    torch.testing.assert_close(out, torch.tensor([[2.0, 0.5], [0.0, -2.0]]), rtol=0, atol=1e-6)


def test_running_norm_zero_variance_dims_do_not_blow_up():
    norm = RunningNorm(3)
    flat = torch.zeros(50, 3)
    flat[:, 0] = torch.linspace(-1, 1, 50)
    flat[:, 2] = 3.0
    norm.update(flat)
    assert norm.var[1] == 0 and norm.var[2] == 0
    out = norm(flat)
    assert torch.isfinite(out).all()
    assert out[:, 1:].abs().max() < 1e-6
    # off the constant the dim is centred but not scaled: x - mean, not +-clip
    torch.testing.assert_close(norm(torch.tensor([[0.0, 0.25, 3.5]]))[0, 1:],
                               torch.tensor([0.25, 0.5]), rtol=0, atol=1e-6)


def test_running_norm_clips():
    norm = RunningNorm(1)
    norm.update(torch.tensor([[-1.0], [1.0]]))
    out = norm(torch.tensor([[50.0], [-50.0], [9.0]]))
    torch.testing.assert_close(out[:, 0], torch.tensor([10.0, -10.0, 9.0]), rtol=0, atol=1e-6)
    small = RunningNorm(1, clip=3.0)
    small.update(torch.tensor([[-1.0], [1.0]]))
    assert small(torch.tensor([[50.0]])).item() == pytest.approx(3.0)


def test_running_norm_frozen_and_state_dict_round_trip():
    norm = RunningNorm(3)
    norm.update(torch.randn(20, 3) * 2 + 1)
    assert set(norm.state_dict()) == {"mean", "var", "count"}
    before = {k: v.clone() for k, v in norm.state_dict().items()}
    norm.frozen = True
    norm.update(torch.randn(20, 3) + 100)
    for k, v in norm.state_dict().items():
        assert torch.equal(v, before[k])
    copy = RunningNorm(3)
    copy.load_state_dict(norm.state_dict())
    x = torch.randn(5, 3)
    assert torch.equal(copy(x), norm(x))
    x.requires_grad_(True)
    norm(x).sum().backward()  # forward is differentiable and never touches the stats
    assert torch.equal(norm.mean, before["mean"])


# --------------------------------------------------------------------------- nets

def test_blind_net_ignores_terrain_and_shapes():
    torch.manual_seed(0)
    net = BlindNet(54, 11)
    x = _obs(16)
    y = x.clone()
    y[:, 54:] = torch.randn(16, 50) * 5
    assert net(x).shape == (16, 11)
    assert torch.equal(net(x), net(y))
    assert torch.equal(net(x), net(x[:, :54]))
    assert net(x.reshape(4, 4, 104)).shape == (4, 4, 11)
    with pytest.raises(ValueError, match="at least 54"):
        net(x[:, :53])


def test_sighted_net_depends_on_terrain_and_shapes():
    torch.manual_seed(0)
    net = SightedNet(54, 50, 11)
    x = _obs(16)
    y = x.clone()
    y[:, 54:] += 0.5
    assert net(x).shape == (16, 11)
    assert (net(x) - net(y)).abs().max() > 1e-4
    torch.testing.assert_close(net(x.reshape(2, 8, 104)).reshape(16, 11), net(x))
    assert net.conv.weight.shape == (8, 1, 3)
    assert net.terrain_fc.in_features == 8 * 48 and net.terrain_fc.out_features == 32
    assert [layer.in_features for layer in net.layers] == [54 + 32, 512 + 32]


def test_sighted_net_equals_the_papers_formula():
    torch.manual_seed(3)
    net = SightedNet(5, 7, 2, hidden=(4, 3), conv_filters=2, conv_width=3, terrain_dense=6)
    for p in net.parameters():  # non-zero biases too
        torch.nn.init.normal_(p)
    x = torch.randn(9, 12)
    char, ter = x[:, :5], x[:, 5:]
    relu = torch.relu
    c = relu(torch.nn.functional.conv1d(ter[:, None, :], net.conv.weight, net.conv.bias))
    f = relu(c.flatten(1) @ net.terrain_fc.weight.T + net.terrain_fc.bias)
    L1, L2, L3 = net.layers[0], net.layers[1], net.out
    h1 = relu(torch.cat([char, f], 1) @ L1.weight.T + L1.bias)
    h2 = relu(torch.cat([h1, f], 1) @ L2.weight.T + L2.bias)
    torch.testing.assert_close(net(x), h2 @ L3.weight.T + L3.bias)
    # the conv slides over the heights: filter k at position j sees heights j..j+2
    k, j = 1, 4
    expect = (net.conv.weight[k, 0] * ter[:, j:j + 3]).sum(1) + net.conv.bias[k]
    torch.testing.assert_close(c[:, k, j], relu(expect))


def test_sighted_net_convolves_by_one_matrix_product_with_the_convs_gradients():
    torch.manual_seed(4)
    net = SightedNet(5, 7, 2, hidden=(4,), conv_filters=2, conv_width=3, terrain_dense=6)
    for p in net.parameters():
        torch.nn.init.normal_(p)
    w = net.conv.weight.detach()
    m = net.conv_matrix().detach()
    assert m.shape == (7, 2 * 5)  # 7 heights -> 2 filters x 5 positions, filter-major
    # column (filter 1, position 2) holds filter 1's taps at heights 2, 3, 4 and zeros elsewhere
    expected = torch.zeros(7)
    expected[2:5] = w[1, 0]
    torch.testing.assert_close(m[:, 1 * 5 + 2], expected, rtol=0, atol=0)
    # same features and same gradients as Conv1d
    ter = torch.randn(6, 7)
    ref = torch.nn.functional.conv1d(ter[:, None, :], net.conv.weight, net.conv.bias)
    (ref.flatten(1) ** 2).sum().backward()
    want = [net.conv.weight.grad.clone(), net.conv.bias.grad.clone()]
    net.zero_grad()
    got = torch.addmm(net.conv.bias.repeat_interleave(5), ter, net.conv_matrix())
    torch.testing.assert_close(got, ref.flatten(1))
    (got ** 2).sum().backward()
    torch.testing.assert_close(net.conv.weight.grad, want[0])
    torch.testing.assert_close(net.conv.bias.grad, want[1])
    # the index buffers are not weights: checkpoints hold the Conv1d's parameters only
    assert not any(k.startswith("_conv") for k in net.state_dict())


def test_parameter_counts_are_the_papers():
    blind = BlindNet(54, 11)
    assert num_parameters(blind) == 54 * 512 + 512 + 512 * 256 + 256 + 256 * 11 + 11
    sighted = SightedNet(54, 50, 11)
    conv = 8 * 1 * 3 + 8
    dense = 8 * 48 * 32 + 32
    assert num_parameters(sighted) == (conv + dense + (54 + 32) * 512 + 512
                                       + (512 + 32) * 256 + 256 + 256 * 11 + 11)
    assert num_parameters(BlindNet(54, 1)) == 54 * 512 + 512 + 512 * 256 + 256 + 256 + 1


@pytest.mark.parametrize("hidden", [(16,), (16, 8, 4)])
@pytest.mark.parametrize("activation", ["tanh", "elu"])
def test_any_depth_and_activation(hidden, activation):
    net = SightedNet(54, 50, 3, hidden=hidden, activation=activation, conv_width=5)
    assert [layer.in_features for layer in net.layers] == [54 + 32, *[h + 32 for h in hidden[:-1]]]
    assert net(_obs(4)).shape == (4, 3)
    assert isinstance(net.act, {"tanh": torch.nn.Tanh, "elu": torch.nn.ELU}[activation])
    assert BlindNet(54, 3, hidden=hidden, activation=activation)(_obs(4)).shape == (4, 3)


def test_init_orthogonal_zero_bias_and_deterministic():
    torch.manual_seed(7)
    pol = build_policy(NetConfig(kind="sighted"))
    w1 = pol.net.layers[0].weight  # (512, 86): orthonormal columns times sqrt(2)
    torch.testing.assert_close(w1.T @ w1, 2.0 * torch.eye(86), rtol=0, atol=1e-4)
    w2 = pol.net.layers[1].weight  # (256, 544): orthonormal rows times sqrt(2)
    torch.testing.assert_close(w2 @ w2.T, 2.0 * torch.eye(256), rtol=0, atol=1e-4)
    wo = pol.net.out.weight  # (11, 256), gain 0.01
    torch.testing.assert_close(wo @ wo.T, 1e-4 * torch.eye(11), rtol=0, atol=1e-8)
    for m in (*pol.net.layers, pol.net.out, pol.net.conv, pol.net.terrain_fc):
        assert torch.count_nonzero(m.bias) == 0
    wb = build_policy(NetConfig()).net.out.weight
    torch.testing.assert_close(wb @ wb.T, 1e-4 * torch.eye(11), rtol=0, atol=1e-8)
    wv = build_value(NetConfig()).net.out.weight  # (1, 256), gain 1
    assert (wv @ wv.T).item() == pytest.approx(1.0, abs=1e-5)
    torch.manual_seed(7)
    again = build_policy(NetConfig(kind="sighted"))
    for a, b in zip(pol.state_dict().values(), again.state_dict().values()):
        assert torch.equal(a, b)
    torch.manual_seed(8)
    other = build_policy(NetConfig(kind="sighted"))
    assert not torch.equal(other.net.layers[0].weight, w1)


# --------------------------------------------------------------------------- policy and critic

def _zero_mean_policy(mean, log_std):
    net = BlindNet(54, 2, hidden=(8,))
    with torch.no_grad():
        for p in net.parameters():
            p.zero_()
        net.out.bias.copy_(torch.tensor(mean))
    pol = GaussianPolicy(net, 54, 2)
    with torch.no_grad():
        pol.log_std.copy_(torch.tensor(log_std))
    return pol


def test_log_prob_and_entropy_hand_computed():
    pol = _zero_mean_policy([0.5, -1.0], [math.log(0.5), math.log(2.0)])
    obs = _obs(3)
    actions = torch.tensor([[0.5, -1.0], [1.5, 1.0], [0.0, -5.0]])
    # dim 0: mean .5, std .5; dim 1: mean -1, std 2; log N = -z^2/2 - log std - log(2 pi)/2
    expect = [
        (0.0 - math.log(0.5)) + (0.0 - math.log(2.0)) - LOG_2PI,
        (-0.5 * 4.0 - math.log(0.5)) + (-0.5 * 1.0 - math.log(2.0)) - LOG_2PI,
        (-0.5 * 1.0 - math.log(0.5)) + (-0.5 * 4.0 - math.log(2.0)) - LOG_2PI,
    ]
    lp = pol.log_prob(obs, actions)
    assert lp.shape == (3,)
    np.testing.assert_allclose(lp.detach().numpy(), expect, rtol=0, atol=1e-5)
    np.testing.assert_allclose(expect[0], -1.8378771, atol=1e-6)
    # entropy (PPO's bonus) = sum(1/2 + log(2 pi)/2 + log std); log .5 + log 2 = 0
    np.testing.assert_allclose(pol.distribution(obs).entropy().sum(-1).detach().numpy(),
                               [1.0 + LOG_2PI] * 3, rtol=0, atol=1e-6)
    d = pol.distribution(obs)
    torch.testing.assert_close(d.stddev, torch.tensor([[0.5, 2.0]]).expand(3, 2))


def test_policy_normalises_then_runs_the_net():
    torch.manual_seed(0)
    pol = build_policy(NetConfig(), action_dim=11)
    assert pol.normalizer.dim == 54 and pol.log_std.shape == (11,)
    assert torch.equal(pol.log_std.detach(), torch.full((11,), -1.0))
    obs = _obs(32) * 3 + 1
    pol.update_normalizer(obs)
    assert torch.all(pol.normalizer.count == 32)
    z = ((obs[:, :54] - pol.normalizer.mean.float()) / torch.sqrt(pol.normalizer.var.float()
                                                                   + 1e-8)).clamp(-10, 10)
    torch.testing.assert_close(pol(obs), pol.net(z), rtol=0, atol=1e-6)
    assert torch.equal(pol(obs), pol(obs[:, :54]))
    assert torch.equal(pol(obs), pol(obs.numpy()))
    assert build_policy(NetConfig(kind="sighted")).normalizer.dim == 104


def test_learn_std_false_keeps_log_std_fixed():
    for learn in (False, True):
        torch.manual_seed(0)
        pol = build_policy(NetConfig(learn_std=learn, hidden=(16,)), action_dim=3)
        assert pol.log_std.requires_grad is learn
        opt = torch.optim.Adam(pol.parameters(), lr=0.1)
        dist = pol.distribution(_obs(8))  # PPO's loss: log-likelihood and entropy bonus
        loss = -dist.log_prob(torch.randn(8, 3)).sum(-1).mean() - dist.entropy().sum(-1).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
        moved = not torch.equal(pol.log_std.detach(), torch.full((3,), -1.0))
        assert moved is learn


def test_policy_and_critic_normalise_the_same_way_by_hand():
    # feature 0 is 0 and 2 (mean 1, var 1: -> -1 and 1); the others are constant (var 0: centred,
    # not scaled -> 0); the terrain features past 54 are not read
    obs = torch.zeros(2, 104)
    obs[:, 0] = torch.tensor([0.0, 2.0])
    obs[:, 1] = 5.0
    obs[:, 54:] = 7.0
    want = torch.zeros(2, 54)
    want[:, 0] = torch.tensor([-1.0, 1.0])
    for module in (GaussianPolicy(BlindNet(54, 2, (4,)), 54, 2),
                   ValueFunction(BlindNet(54, 1, (4,)), 54)):
        module.update_normalizer(obs)
        torch.testing.assert_close(module.normalize(obs), want)
        name = type(module).__name__
        with pytest.raises(ValueError, match=f"{name} needs observations with at least 54"):
            module.normalize(torch.zeros(2, 10))
        with pytest.raises(ValueError, match=f"{name} needs observations with at least 54"):
            module.update_normalizer(np.zeros((2, 10), np.float32))


def test_value_function_shape():
    torch.manual_seed(0)
    v = build_value(NetConfig(kind="sighted"))
    assert v(_obs(7)).shape == (7,)
    assert build_value(NetConfig())(_obs(5)).shape == (5,)
    assert v.normalizer.dim == 104 and v.net.out_dim == 1


# --------------------------------------------------------------------------- specs

@pytest.mark.parametrize("kind", ["blind", "sighted"])
def test_spec_round_trip(kind):
    torch.manual_seed(1)
    cfg = NetConfig(kind=kind, hidden=(32, 16), activation="elu", learn_std=False)
    for module in (build_policy(cfg, action_dim=5), build_value(cfg)):
        module.update_normalizer(_obs(20) * 2)
        spec = json.loads(json.dumps(module.spec()))
        assert spec["kind"] == kind and spec["hidden"] == [32, 16]
        torch.manual_seed(99)
        again = from_spec(spec)
        assert type(again) is type(module) and again.spec() == module.spec()
        again.load_state_dict(module.state_dict())
        obs = _obs(10, seed=5)
        assert torch.equal(again(obs), module(obs))
        if isinstance(module, GaussianPolicy):
            assert torch.equal(again.log_std, module.log_std) and not again.learn_std
    net = SightedNet(54, 50, 4, hidden=(8,))
    rebuilt = from_spec(net.spec())
    rebuilt.load_state_dict(net.state_dict())
    assert torch.equal(rebuilt(_obs(3)), net(_obs(3)))



@pytest.mark.parametrize("kind", ["blind", "sighted"])
def test_from_spec_skips_the_qr_and_draws_as_a_fresh_build(kind, monkeypatch):
    """A rebuild whose weights are loaded next skips orthogonal_'s QR, yet leaves torch's
    random stream where a fresh build leaves it: a run that loads a net trains as before."""
    cfg = NetConfig(kind=kind, hidden=(32, 16))
    for build in (lambda: build_policy(cfg, action_dim=5), lambda: build_value(cfg)):
        torch.manual_seed(7)
        fresh = build()
        after_fresh = torch.get_rng_state()
        spec = fresh.spec()

        def no_qr(*args, **kwargs):
            raise AssertionError("from_spec orthogonalised weights it is about to overwrite")

        monkeypatch.setattr(torch.linalg, "qr", no_qr)
        torch.manual_seed(7)
        rebuilt = from_spec(spec)
        assert torch.equal(torch.get_rng_state(), after_fresh)
        monkeypatch.undo()
        rebuilt.load_state_dict(fresh.state_dict())
        obs = _obs(4, seed=2)
        assert torch.equal(rebuilt(obs), fresh(obs))
        w = fresh.net.layers[0].weight  # the fresh build's weights are orthogonal
        assert torch.allclose(w.T @ w if w.shape[0] >= w.shape[1] else w @ w.T,
                              2.0 * torch.eye(min(w.shape)), atol=1e-5)

def test_from_spec_rejects_bad_specs():
    spec = build_policy(NetConfig(hidden=(8,))).spec()
    with pytest.raises(ValueError, match="module"):
        from_spec({**spec, "module": "q_function"})
    with pytest.raises(ValueError, match="kind"):
        from_spec({**spec, "kind": "x-ray"})
    with pytest.raises(ValueError, match="conv_width"):
        from_spec({**spec, "conv_width": 3})  # not a field of a blind net


# --------------------------------------------------------------------------- NetConfig

@pytest.mark.parametrize("field,value,allowed", [
    ("kind", "hybrid", "'blind', 'sighted'"),
    ("activation", "sigmoid", "'relu', 'tanh', 'elu'"),
    ("hidden", (), "positive integers"),
    ("hidden", (512, 0), "positive integers"),
    ("conv_filters", 0, "positive integer"),
    ("conv_width", 51, "<= 50"),
    ("terrain_dense", 2.5, "positive integer"),
    ("init_log_std", float("nan"), "finite"),
    ("learn_std", "yes", "true or false"),
])
def test_net_config_validation_names_the_field(field, value, allowed):
    with pytest.raises(ValueError, match=f"NetConfig.{field} must") as err:
        NetConfig(**{field: value})
    assert allowed in str(err.value)


def test_net_config_defaults_and_loader():
    cfg = NetConfig()
    assert (cfg.kind, cfg.hidden, cfg.activation) == ("blind", (512, 256), "relu")
    assert (cfg.conv_filters, cfg.conv_width, cfg.terrain_dense) == (8, 3, 32)
    assert NetConfig(hidden=[64, 32]).hidden == (64, 32)
    assert from_dict(NetConfig, {"kind": "sighted", "hidden": [64]}).hidden == (64,)
    with pytest.raises(ConfigError, match="kind"):
        from_dict(NetConfig, {"kind": "hybrid"})
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.kind = "sighted"


# --------------------------------------------------------------------------- input injection

def _random_blind(module):
    """Give a fresh blind module non-trivial weights, biases, log_std and statistics."""
    torch.manual_seed(11)
    with torch.no_grad():
        for p in module.parameters():
            p.normal_(0.0, 0.1)
    module.update_normalizer(torch.randn(300, 104) * 2 + 0.5)
    return module


def _snapshot(module):
    return {k: v.clone() for k, v in module.state_dict().items()}


def _same(module, snap):
    return all(torch.equal(v, snap[k]) for k, v in module.state_dict().items())


@pytest.mark.parametrize("which", ["policy", "value"])
def test_injection_preserves_outputs_exactly(which):
    cfg = NetConfig(hidden=(64, 32))
    old = _random_blind(build_policy(cfg, 11) if which == "policy" else build_value(cfg))
    snap = _snapshot(old)
    new = inject_terrain(old)
    assert new.kind == "sighted" and type(new) is type(old)
    assert new.normalizer.dim == 104 and new.net.hidden == (64, 32)
    obs = _obs(256, seed=2, terrain_scale=2.0)
    assert (new(obs) - old(obs)).abs().max() < 1e-6
    terrain_changed = obs.clone()
    terrain_changed[:, 54:] = torch.randn(256, 50) * 3
    assert (new(terrain_changed) - old(obs)).abs().max() < 1e-6
    if which == "policy":
        assert torch.equal(new.log_std, old.log_std)
        torch.testing.assert_close(new.distribution(obs).stddev, old.distribution(obs).stddev)
    # the weights from f into each hidden layer are 0; the rest is the old net
    assert torch.count_nonzero(new.net.layers[0].weight[:, 54:]) == 0
    assert torch.count_nonzero(new.net.layers[1].weight[:, 64:]) == 0
    assert torch.equal(new.net.layers[1].weight[:, :64], old.net.layers[1].weight)
    assert torch.equal(new.net.out.weight, old.net.out.weight)
    assert torch.count_nonzero(new.net.conv.weight) > 0
    n = new.normalizer
    assert torch.equal(n.mean[:54], old.normalizer.mean) and torch.equal(n.var[:54],
                                                                          old.normalizer.var)
    assert torch.equal(n.count[:54], old.normalizer.count)
    assert torch.count_nonzero(n.mean[54:]) == 0 and torch.all(n.var[54:] == 1)
    assert torch.count_nonzero(n.count[54:]) == 0
    assert _same(old, snap)


def test_injection_gradients_reach_the_new_weights_in_order():
    old = _random_blind(build_policy(NetConfig(hidden=(64, 32)), 11))
    snap = _snapshot(old)
    new = inject_terrain(old)
    obs, target = _obs(64, seed=4, terrain_scale=1.0), torch.randn(64, 11)
    opt = torch.optim.SGD(new.parameters(), lr=0.05)
    branch = {k: v.clone() for k, v in new.net.state_dict().items()
              if k.startswith(("conv.", "terrain_fc."))}

    def step():
        opt.zero_grad()
        torch.nn.functional.mse_loss(new(obs), target).backward()
        opt.step()

    step()
    # step 1: the zero connecting weights move (f != 0); the branch below them cannot yet
    assert torch.count_nonzero(new.net.layers[0].weight[:, 54:]) > 0
    assert torch.count_nonzero(new.net.layers[1].weight[:, 64:]) > 0
    for k, v in new.net.state_dict().items():
        if k in branch:
            assert torch.equal(v, branch[k]), k
    step()
    # step 2: the connecting weights are non-zero, so the conv and dense layers learn too
    for k in ("conv.weight", "terrain_fc.weight"):
        assert not torch.equal(new.net.state_dict()[k], branch[k]), k
    assert _same(old, snap)
    assert old.net.layers[0].weight.grad is None


def test_injection_keeps_learn_std_and_trains_terrain_stats_from_scratch():
    old = _random_blind(build_policy(NetConfig(hidden=(16,), learn_std=False), 3))
    new = inject_terrain(old)
    assert not new.log_std.requires_grad
    terrain = torch.randn(40, 104)
    new.normalizer.update(terrain)
    # the terrain dims had no data, so they now hold exactly the batch's statistics
    torch.testing.assert_close(new.normalizer.mean[54:], terrain[:, 54:].double().mean(0))
    assert torch.all(new.normalizer.count[54:] == 40)
    assert torch.all(new.normalizer.count[:54] == 340)


def test_injecting_a_sighted_module_raises():
    with pytest.raises(ValueError, match="already sighted"):
        inject_terrain(build_policy(NetConfig(kind="sighted", hidden=(8,))))
    with pytest.raises(ValueError, match="already sighted"):
        inject_terrain(build_value(NetConfig(kind="sighted", hidden=(8,))))
    with pytest.raises(TypeError, match="GaussianPolicy or ValueFunction"):
        inject_terrain(BlindNet(54, 2, hidden=(8,)))


def test_injected_module_spec_round_trips():
    new = inject_terrain(_random_blind(build_policy(NetConfig(hidden=(16, 8)), 4)))
    again = from_spec(json.loads(json.dumps(new.spec())))
    again.load_state_dict(new.state_dict())
    obs = _obs(6)
    assert torch.equal(again(obs), new(obs))
    assert isinstance(again.net, SightedNet) and again.spec() == new.spec()


def test_value_function_rejects_wrong_net():
    with pytest.raises(ValueError, match="1 output"):
        ValueFunction(BlindNet(54, 2), 54)
    with pytest.raises(ValueError, match="obs_dim"):
        GaussianPolicy(BlindNet(54, 2), 104, 2)


def test_cached_normalisation_and_convolution_follow_every_change_of_their_tensors():
    torch.manual_seed(6)
    norm = RunningNorm(3)
    x = torch.randn(5, 3)
    norm.update(torch.randn(20, 3) * 2 + 1)
    first = norm(x)
    torch.testing.assert_close(first, ((x - norm.mean.float()) * norm.scale().float()).clamp(-10, 10))
    norm.update(torch.randn(20, 3) * 5 - 3)  # the statistics moved: so does the output
    assert not torch.allclose(norm(x), first)
    other = RunningNorm(3)
    other.load_state_dict(norm.state_dict())
    norm.mean.add_(1.0)  # an in-place edit, as input injection makes
    torch.testing.assert_close(norm(x), ((x - norm.mean.float()) * norm.scale().float()).clamp(-10, 10))
    torch.testing.assert_close(other(x), ((x - other.mean.float()) * other.scale().float()).clamp(-10, 10))

    net = SightedNet(5, 7, 2, hidden=(4,), conv_filters=2, conv_width=3, terrain_dense=6)
    obs = torch.randn(3, 12)
    with torch.no_grad():
        before = net(obs)
        net.conv.weight.mul_(2.0)  # as an optimiser step does
        after = net(obs)
    assert not torch.allclose(before, after)
    torch.testing.assert_close(after, net(obs))  # with autograd: built afresh, the same


@pytest.mark.parametrize("kind, activation", [("blind", "relu"), ("sighted", "relu"),
                                              ("sighted", "tanh"), ("blind", "elu")])
def test_the_policy_as_numpy_gives_its_numbers_on_a_copy_of_its_weights(kind, activation):
    torch.manual_seed(3)
    policy = build_policy(NetConfig(kind=kind, hidden=(16, 8), activation=activation))
    policy.update_normalizer(torch.randn(50, 104) * 2.0 + 1.0)
    obs = np.random.default_rng(0).normal(size=(7, 104)).astype(np.float32) * 3.0
    act = policy.as_numpy()
    with torch.no_grad():
        expected = policy(torch.as_tensor(obs)).numpy()
    assert act(obs).dtype == np.float32
    np.testing.assert_array_equal(act(obs), expected)
    np.testing.assert_array_equal(act(obs.astype(np.float64)), expected)
    with torch.no_grad():  # later changes do not reach the copy
        for p in policy.parameters():
            p.add_(1.0)
        policy.update_normalizer(torch.randn(50, 104))
    np.testing.assert_array_equal(act(obs), expected)
    with pytest.raises(ValueError, match="observations"):
        act(obs[:, :40])

