format: jb-book
root: book/intro
parts:
  - caption: Foundations
    chapters:
      - file: notebooks/01_environments
  - caption: The method
    chapters:
      - file: notebooks/02_goal_exploration
      - file: notebooks/03_encoders_and_distance
      - file: notebooks/04_following_instructions
  - caption: Baselines
    chapters:
      - file: notebooks/05_baselines
  - caption: Experiments
    chapters:
      - file: notebooks/06_data_efficiency
      - file: notebooks/07_instruction_swap
      - file: notebooks/08_action_swap
      - file: notebooks/09_noise_ablation
      - file: notebooks/10_language
      - file: notebooks/11_maze
      - file: book/reproduction
  - caption: Back matter
    chapters:
      - file: book/cluster
      - file: book/your_environment
      - file: book/bibliography
