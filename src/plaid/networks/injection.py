"""Input injection (paper section 5.2 and appendix 8.3): give a blind module terrain features.

The new sighted module is built with fresh random weights, then the part that matches the blind
design (every hidden layer's weights on its old inputs and its bias, the output layer, log_std,
the normaliser's statistics of the character features) is copied over, and the weights that
connect the new terrain features ``f`` to the hidden layers are set to 0. So the new module
computes the same function as the old one, while the gradients with respect to those zero
weights are ``f``-weighted and non-zero: training first moves the connecting weights, and then
(once they are non-zero) the convolution and dense terrain layers below them.
"""

from __future__ import annotations

import torch
from torch import nn

from plaid.networks.models import GaussianPolicy, ValueFunction
from plaid.networks.nets import BlindNet, SightedNet
from plaid.networks.normalizer import RunningNorm
from plaid.task.observations import TERRAIN_SAMPLES


def _inject_net(old: BlindNet, terrain_dim: int, conv_filters: int, conv_width: int,
                terrain_dense: int) -> SightedNet:
    new = SightedNet(old.obs_dim, terrain_dim, old.out_dim, old.hidden, conv_filters, conv_width,
                     terrain_dense, old.activation)
    ref = old.out.weight
    new.to(device=ref.device, dtype=ref.dtype)
    with torch.no_grad():
        for old_layer, new_layer in zip(old.layers, new.layers):
            n_in = old_layer.in_features
            new_layer.weight[:, :n_in].copy_(old_layer.weight)
            new_layer.weight[:, n_in:].zero_()
            new_layer.bias.copy_(old_layer.bias)
        new.out.weight.copy_(old.out.weight)
        new.out.bias.copy_(old.out.bias)
    return new


def _inject_normalizer(old: RunningNorm, new: RunningNorm) -> None:
    with torch.no_grad():
        d = old.dim
        new.mean.zero_()
        new.var.fill_(1.0)
        new.count.zero_()
        new.mean[:d].copy_(old.mean)
        new.var[:d].copy_(old.var)
        new.count[:d].copy_(old.count)
    new.clip, new.eps, new.min_var, new.frozen = old.clip, old.eps, old.min_var, old.frozen


def inject_terrain(module: GaussianPolicy | ValueFunction, terrain_dim: int = TERRAIN_SAMPLES,
                   conv_filters: int = 8, conv_width: int = 3,
                   terrain_dense: int = 32) -> GaussianPolicy | ValueFunction:
    """A sighted copy of the blind policy or critic ``module`` with the same outputs.

    The terrain branch (conv, dense) takes a fresh orthogonal init from torch's global RNG; the
    new normaliser keeps the character statistics and starts the terrain ones at mean 0, var 1
    with no data (count 0), so its first ``update`` sets them to the batch's. ``module`` itself
    is not modified. Raises ``ValueError`` for a module that is already sighted and
    ``TypeError`` for anything but a :class:`GaussianPolicy` / :class:`ValueFunction`.
    """
    if not isinstance(module, (GaussianPolicy, ValueFunction)):
        raise TypeError(f"inject_terrain takes a GaussianPolicy or ValueFunction, "
                        f"got {type(module).__name__}")
    if isinstance(module.net, SightedNet):
        raise ValueError("inject_terrain: the module is already sighted (it has terrain "
                         "inputs); only a blind module can be injected")
    if not isinstance(module.net, BlindNet):
        raise TypeError(f"inject_terrain: unknown net type {type(module.net).__name__}")
    net = _inject_net(module.net, terrain_dim, conv_filters, conv_width, terrain_dense)
    new: nn.Module
    if isinstance(module, GaussianPolicy):
        new = GaussianPolicy(net, net.input_dim, module.action_dim, module.init_log_std,
                             module.learn_std)
        new.log_std.data = module.log_std.detach().clone()
    else:
        new = ValueFunction(net, net.input_dim)
    old_norm = module.normalizer
    new.normalizer.to(device=old_norm.mean.device, dtype=old_norm.mean.dtype)
    _inject_normalizer(old_norm, new.normalizer)
    new.train(module.training)
    return new
