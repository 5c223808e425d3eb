format: jb-book
root: book/intro
parts:
  - caption: "DUDC: direct update on direction cosines"
    chapters:
      - file: notebooks/01_emmp_maturation
      - file: notebooks/02_reversible_step_size_table1
  - caption: "HCGS: high-dimensional conjugate-gradient search"
    chapters:
      - file: notebooks/03_amnesic_averaging
      - file: notebooks/04_dski_cg_hcgs
  - caption: "Memory"
    chapters:
      - file: notebooks/05_memory_ihdr
  - caption: Speech
    chapters:
      - file: notebooks/06_vowel_learning
  - caption: Teaching
    chapters:
      - file: notebooks/07_teach_it_yourself
  - caption: "Beyond the paper"
    chapters:
      - file: notebooks/08_beyond_table1
      - file: notebooks/09_what_the_paper_ran
      - file: notebooks/10_teaching_by_ear
      - file: notebooks/11_raising_the_robot
      - file: notebooks/12_speak_to_it
      - file: notebooks/13_table1_noisy_comparisons
  - caption: Appendix
    chapters:
      - file: book/architecture
      - file: book/security
      - file: book/bibliography
