mlp-mappo:
- actor_lr=0.000680983
- critic_lr=0.000903398
- anneal_lr=true
- entropy_start=0.0335077
- entropy_end=0.00918792
- epochs=8
- minibatch=712
- gae_lambda=0.82372
- huber_delta=3.2617
qmix:
- lr=0.0005
- epsilon_start=1
- epsilon_end=0.05
- epsilon_anneal_share=0.4
- target_tau=0.01
- replay_episodes=64
- gradient_steps=100
tag-mappo:
- actor_lr=0.000680983
- critic_lr=0.000903398
- anneal_lr=true
- entropy_start=0.0335077
- entropy_end=0.00918792
- epochs=8
- minibatch=712
- gae_lambda=0.82372
- huber_delta=3.2617
