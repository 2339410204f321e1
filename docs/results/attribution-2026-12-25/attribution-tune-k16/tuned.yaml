mlp-mappo:
- actor_lr=0.0001
- critic_lr=0.0005
- anneal_lr=true
- entropy_start=0.1
- entropy_end=0.01
- epochs=10
- minibatch=1024
- gae_lambda=0.95
- huber_delta=2
mlp-mappo-as:
- actor_lr=0.000680983
- critic_lr=0.000903398
- anneal_lr=true
- entropy_start=0.0335077
- entropy_end=0.00918792
- epochs=8
- minibatch=1024
- gae_lambda=0.82372
- huber_delta=3.2617
mlp-mappo-as-narrow:
- actor_lr=0.000680983
- critic_lr=0.000903398
- anneal_lr=true
- entropy_start=0.0335077
- entropy_end=0.00918792
- epochs=8
- minibatch=1024
- gae_lambda=0.82372
- huber_delta=3.2617
tag-mappo:
- actor_lr=0.000680983
- critic_lr=0.000903398
- anneal_lr=true
- entropy_start=0.0335077
- entropy_end=0.00918792
- epochs=8
- minibatch=1024
- gae_lambda=0.82372
- huber_delta=3.2617
tag-mappo-mean:
- actor_lr=0.0001
- critic_lr=0.0005
- anneal_lr=true
- entropy_start=0.1
- entropy_end=0.01
- epochs=10
- minibatch=1024
- gae_lambda=0.95
- huber_delta=2
